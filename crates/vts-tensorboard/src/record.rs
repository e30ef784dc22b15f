//! TFRecord framing, as TensorFlow's `tensorflow/core/lib/io/record_writer.cc` writes it: each
//! record is
//!
//! ```text
//! u64 length (little-endian) | u32 masked CRC-32C of those 8 bytes | data | u32 masked CRC-32C of data
//! ```
//!
//! where the mask is `((crc >> 15) | (crc << 17)) + 0xa282ead8` (`tensorflow/core/lib/hash/crc32c.h`).

/// The constant TensorFlow adds to a rotated CRC (`kMaskDelta`).
const MASK_DELTA: u32 = 0xa282_ead8;

/// The bytes a record takes besides its data.
pub const OVERHEAD: usize = 8 + 4 + 4;

/// TensorFlow's masked CRC-32C.
pub fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(MASK_DELTA)
}

/// `data` framed as one record.
pub fn frame(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(data.len() + OVERHEAD);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc(data).to_le_bytes());
    out
}

/// The data of the record at the start of `bytes` and the record's whole length, or `None` when
/// `bytes` does not start with a whole, intact record (a torn or damaged tail).
pub fn unframe(bytes: &[u8]) -> Option<(&[u8], usize)> {
    let len_bytes = bytes.get(..8)?;
    let len_crc = u32::from_le_bytes(bytes.get(8..12)?.try_into().ok()?);
    if masked_crc(len_bytes) != len_crc {
        return None;
    }
    let len = usize::try_from(u64::from_le_bytes(len_bytes.try_into().ok()?)).ok()?;
    let end = 12usize.checked_add(len)?;
    let data = bytes.get(12..end)?;
    let data_crc = u32::from_le_bytes(bytes.get(end..end + 4)?.try_into().ok()?);
    (masked_crc(data) == data_crc).then_some((data, end + 4))
}

/// Whether `bytes`, which hold no whole record, may be the start of one cut short (a write that
/// died): fewer bytes than a length and its check, or an intact length that asks for more bytes
/// than there are. A length whose check fails, or a record of its whole length whose data fails
/// its check, is damage, not a torn write.
pub fn torn(bytes: &[u8]) -> bool {
    let (Some(len_bytes), Some(len_crc)) = (bytes.get(..8), bytes.get(8..12)) else {
        return true;
    };
    if masked_crc(len_bytes) != u32::from_le_bytes(len_crc.try_into().expect("4 bytes")) {
        return false;
    }
    let len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes"));
    len.saturating_add(OVERHEAD as u64) > bytes.len() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_is_castagnoli() {
        // The check value of CRC-32C (RFC 3720, B.4): "123456789" -> 0xE3069283.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
    }

    #[test]
    fn a_frame_unframes_to_its_data() {
        let framed = frame(b"hello");
        assert_eq!(framed.len(), 5 + OVERHEAD);
        assert_eq!(unframe(&framed), Some((&b"hello"[..], framed.len())));
    }

    #[test]
    fn a_torn_or_flipped_record_is_refused() {
        let framed = frame(b"hello");
        for cut in 0..framed.len() {
            assert_eq!(unframe(&framed[..cut]), None, "cut at {cut}");
        }
        for i in 0..framed.len() {
            let mut bad = framed.clone();
            bad[i] ^= 0x10;
            assert_eq!(unframe(&bad), None, "flipped byte {i}");
        }
    }

    #[test]
    fn a_cut_record_is_torn_and_a_flipped_one_is_not() {
        let framed = frame(b"hello");
        for cut in 0..framed.len() {
            assert!(torn(&framed[..cut]), "cut at {cut}");
        }
        // A flipped byte of the length's check or of the data (the record whole): damage.
        for i in (8..12).chain(12..framed.len()) {
            let mut bad = framed.clone();
            bad[i] ^= 0x10;
            assert!(!torn(&bad), "flipped byte {i}");
        }
    }
}
