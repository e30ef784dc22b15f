//! The three protobuf messages a scalar needs, declared with `prost`'s derive: the subset of
//! TensorFlow's `tensorflow/core/util/event.proto` (`Event`) and
//! `tensorflow/core/framework/summary.proto` (`Summary`, `Summary.Value`) that TensorBoard reads
//! scalars from. Field numbers are those of the `.proto` files; fields we never write are left
//! out, which protobuf allows (a reader skips what it does not know, and a missing field is its
//! default).

/// `tensorflow.Event`: one record of an event file.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Event {
    /// Seconds since the Unix epoch when the event was written (`double wall_time = 1`).
    #[prost(double, tag = "1")]
    pub wall_time: f64,
    /// The global step (`int64 step = 2`).
    #[prost(int64, tag = "2")]
    pub step: i64,
    /// The first record of a file names the format (`string file_version = 3`, in the `what`
    /// oneof), `"brain.Event:2"`.
    #[prost(string, optional, tag = "3")]
    pub file_version: Option<String>,
    /// The values logged at this step (`Summary summary = 5`, in the `what` oneof).
    #[prost(message, optional, tag = "5")]
    pub summary: Option<Summary>,
}

/// `tensorflow.Summary`: the values of one event.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Summary {
    /// `repeated Value value = 1`.
    #[prost(message, repeated, tag = "1")]
    pub value: Vec<Value>,
}

/// `tensorflow.Summary.Value`: one tagged scalar.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Value {
    /// The curve's name, `group/name` by TensorBoard's habit (`string tag = 1`).
    #[prost(string, tag = "1")]
    pub tag: String,
    /// The scalar (`float simple_value = 2`, in the `value` oneof).
    #[prost(float, optional, tag = "2")]
    pub simple_value: Option<f32>,
}
