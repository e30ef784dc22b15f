//! Every relative link in the repository's Markdown files resolves: the file or folder it names
//! exists inside the repository, and an `#anchor` into a Markdown file names one of its headings
//! as GitHub slugs them. Links to the web are not followed: the check runs offline, in
//! milliseconds.
//!
//! The Markdown read is what the repository's files use: inline links and images
//! (`[text](target "title")`, `![alt](<target>)`) and reference definitions (`[label]: target`),
//! outside fenced code blocks and code spans, and ATX headings (`## Title`) as anchors.

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

/// One link that does not resolve: where it is, what it says and why it fails.
#[derive(Debug, PartialEq)]
struct Broken {
    file: String,
    line: usize,
    target: String,
    why: String,
}

impl std::fmt::Display for Broken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}: ({}) {}",
            self.file, self.line, self.target, self.why
        )
    }
}

/// The Markdown files under `root`, sorted, leaving out hidden entries (`.git`, `.venv`, ...)
/// and the top-level folders the root `.gitignore` anchors (`/target`, `/results`, ...), which
/// hold build and run outputs rather than the repository's documents.
fn markdown_files(root: &Path) -> Vec<PathBuf> {
    let ignored: HashSet<String> = fs::read_to_string(root.join(".gitignore"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| l.trim().strip_prefix('/'))
        .map(|l| l.trim_end_matches('/').to_string())
        .collect();
    let mut files = Vec::new();
    let mut dirs = vec![root.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        for entry in fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with('.') || (dir == root && ignored.contains(&name)) {
                continue;
            }
            if path.is_dir() {
                dirs.push(path);
            } else if name.ends_with(".md") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// Whether `line` opens or closes a fenced code block (three or more backticks or tildes).
fn is_fence(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with("```") || t.starts_with("~~~")
}

/// `line` with its code spans blanked out, so that a link written inside backticks is not read
/// as one. A run of n backticks closes only at the next run of exactly n.
fn without_code_spans(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::with_capacity(line.len());
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '`' {
            out.push(chars[i]);
            i += 1;
            continue;
        }
        let run = chars[i..].iter().take_while(|&&c| c == '`').count();
        let mut j = i + run;
        let mut close = None;
        while j < chars.len() {
            if chars[j] == '`' {
                let r = chars[j..].iter().take_while(|&&c| c == '`').count();
                if r == run {
                    close = Some(j);
                    break;
                }
                j += r;
            } else {
                j += 1;
            }
        }
        match close {
            Some(j) => {
                out.extend(std::iter::repeat_n(' ', j + run - i));
                i = j + run;
            }
            None => {
                out.extend(&chars[i..i + run]);
                i += run;
            }
        }
    }
    out
}

/// The link destinations of one line (code spans already blanked): each inline link's or
/// image's `(...)`, parentheses balanced, and a reference definition's target.
fn destinations(line: &str) -> Vec<String> {
    let mut found = Vec::new();
    let trimmed = line.trim_start();
    if let Some(rest) = trimmed.strip_prefix('[')
        && let Some(end) = rest.find("]:")
    {
        found.push(rest[end + 2..].trim().to_string());
    }
    let bytes = line.as_bytes();
    let mut from = 0;
    while let Some(at) = line[from..].find("](") {
        let start = from + at + 2;
        let mut depth = 1;
        let mut end = start;
        while end < bytes.len() {
            match bytes[end] {
                b'(' => depth += 1,
                b')' => {
                    depth -= 1;
                    if depth == 0 {
                        break;
                    }
                }
                _ => {}
            }
            end += 1;
        }
        found.push(line[start..end].trim().to_string());
        from = end.min(bytes.len());
    }
    found
        .into_iter()
        .map(|d| match d.strip_prefix('<') {
            Some(rest) => rest.split('>').next().unwrap_or("").to_string(),
            // A title follows the destination after a space.
            None => d.split_whitespace().next().unwrap_or("").to_string(),
        })
        .collect()
}

/// `%XX` escapes decoded (a link to `a%20b.md` names `a b.md`).
fn percent_decoded(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let Some(b) = std::str::from_utf8(&bytes[i + 1..i + 3])
                .ok()
                .and_then(|hex| u8::from_str_radix(hex, 16).ok())
        {
            out.push(b);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A heading's text as it renders: images and links reduced to their text, code spans to their
/// content, emphasis markers dropped.
fn rendered(heading: &str) -> String {
    let mut s = heading.to_string();
    // `[text](target)` and `![alt](target)` become `text` and `alt`, innermost first.
    while let Some(open) = s.find("](") {
        let Some(start) = s[..open].rfind('[') else {
            break;
        };
        let close = match s[open + 2..].find(')') {
            Some(c) => open + 2 + c,
            None => break,
        };
        let bang = start > 0 && s.as_bytes()[start - 1] == b'!';
        let text = s[start + 1..open].to_string();
        s.replace_range(if bang { start - 1 } else { start }..=close, &text);
    }
    s.replace(['`', '*'], "")
}

/// GitHub's anchor for a heading (github-slugger): the rendered text lower-cased, every
/// character but letters, digits, spaces, hyphens and underscores dropped, spaces made hyphens.
fn slug(heading: &str) -> String {
    rendered(heading)
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown text's headings, a repeated slug numbered `-1`, `-2`, ... as GitHub
/// numbers it.
fn anchors(text: &str) -> HashSet<String> {
    let mut seen = HashSet::new();
    let mut in_fence = false;
    for line in text.lines() {
        if is_fence(line) {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if !(1..=6).contains(&hashes) || !line[hashes..].starts_with([' ', '\t']) {
            continue;
        }
        // A closing run of `#`s is not part of the heading.
        let title = line[hashes..].trim().trim_end_matches('#').trim_end();
        let base = slug(title);
        let mut anchor = base.clone();
        let mut n = 0;
        while seen.contains(&anchor) {
            n += 1;
            anchor = format!("{base}-{n}");
        }
        seen.insert(anchor);
    }
    seen
}

/// Every link of `files` (Markdown files under `root`) that does not resolve.
fn broken_links(root: &Path, files: &[PathBuf]) -> Vec<Broken> {
    let root = root.canonicalize().unwrap();
    let mut broken = Vec::new();
    for file in files {
        let text = fs::read_to_string(file).unwrap();
        let shown = file
            .strip_prefix(&root)
            .unwrap_or(file)
            .display()
            .to_string();
        let mut in_fence = false;
        for (n, line) in text.lines().enumerate() {
            if is_fence(line) {
                in_fence = !in_fence;
                continue;
            }
            if in_fence {
                continue;
            }
            for target in destinations(&without_code_spans(line)) {
                let fail = |why: &str| Broken {
                    file: shown.clone(),
                    line: n + 1,
                    target: target.clone(),
                    why: why.to_string(),
                };
                if target.is_empty() {
                    broken.push(fail("an empty link"));
                    continue;
                }
                if target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                let (path, anchor) = match target.split_once('#') {
                    Some((p, a)) => (p, Some(a)),
                    None => (target.as_str(), None),
                };
                let path = percent_decoded(path);
                let resolved = if path.is_empty() {
                    file.clone()
                } else if let Some(from_root) = path.strip_prefix('/') {
                    root.join(from_root)
                } else {
                    file.parent().unwrap().join(&path)
                };
                let Ok(resolved) = resolved.canonicalize() else {
                    broken.push(fail("no such file or folder"));
                    continue;
                };
                if !resolved.starts_with(&root) {
                    broken.push(fail("outside the repository"));
                    continue;
                }
                let Some(anchor) = anchor else { continue };
                if resolved.extension().is_none_or(|e| e != "md") {
                    // Anchors into source files (`#L10`) are GitHub's line numbers: not checked.
                    continue;
                }
                let heads = anchors(&fs::read_to_string(&resolved).unwrap());
                if !heads.contains(&percent_decoded(anchor)) {
                    broken.push(fail("no heading has this anchor"));
                }
            }
        }
    }
    broken
}

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

#[test]
fn every_relative_link_in_the_markdown_resolves() {
    let root = repository();
    let files = markdown_files(&root);
    assert!(
        files.iter().any(|f| f.ends_with("README.md")),
        "no README.md found under {}",
        root.display()
    );
    let broken = broken_links(&root, &files);
    let list: Vec<String> = broken.iter().map(ToString::to_string).collect();
    assert!(
        broken.is_empty(),
        "{} broken links:\n{}",
        broken.len(),
        list.join("\n")
    );
}

#[test]
fn a_missing_file_a_missing_anchor_and_a_link_out_of_the_repository_are_found() {
    let outer = Path::new(env!("CARGO_TARGET_TMPDIR")).join("doc_links_fixture");
    let _ = fs::remove_dir_all(&outer);
    let root = outer.join("repo");
    fs::create_dir_all(root.join("docs")).unwrap();
    fs::write(outer.join("outside.md"), "# Outside\n").unwrap();
    fs::write(
        root.join("docs/guide.md"),
        "# Guide\n\n## The two presets: the paper, the code\n\n## Usage\n\n## Usage\n",
    )
    .unwrap();
    fs::write(
        root.join("README.md"),
        "# Top\n\
         [ok](docs/guide.md) [ok](docs/guide.md#the-two-presets-the-paper-the-code)\n\
         [ok](docs/guide.md#usage-1 \"a title\") ![ok](<docs/guide.md>) [ok](#top) [ok](docs/)\n\
         [web](https://example.org/missing.md) `[code](missing.md)`\n\
         [gone](docs/missing.md)\n\
         [no anchor](docs/guide.md#usage-2)\n\
         [out](../outside.md)\n\
         ```\n[fenced](missing.md)\n```\n\
         [ref]: docs/also-missing.md\n",
    )
    .unwrap();
    let files = markdown_files(&root);
    assert_eq!(files.len(), 2);
    let found: Vec<String> = broken_links(&root, &files)
        .iter()
        .map(ToString::to_string)
        .collect();
    assert_eq!(
        found,
        [
            "README.md:5: (docs/missing.md) no such file or folder",
            "README.md:6: (docs/guide.md#usage-2) no heading has this anchor",
            "README.md:7: (../outside.md) outside the repository",
            "README.md:11: (docs/also-missing.md) no such file or folder",
        ]
    );
}

#[test]
fn anchors_are_githubs_slugs() {
    assert_eq!(
        slug("The two presets: the paper as written, the published code as it ran"),
        "the-two-presets-the-paper-as-written-the-published-code-as-it-ran"
    );
    assert_eq!(
        slug("At 3e6 steps: all five ([`at-3m/`](at-3m/report.md))"),
        "at-3e6-steps-all-five-at-3m"
    );
    assert_eq!(
        slug("`cargo xtask test --repeat N`"),
        "cargo-xtask-test---repeat-n"
    );
    assert_eq!(
        slug("What **holds** the_update back?"),
        "what-holds-the_update-back"
    );
    let heads = anchors("# A\n## B\n## B\n```\n## C\n```\n### D ###\n");
    let want: HashSet<String> = ["a", "b", "b-1", "d"].map(String::from).into();
    assert_eq!(heads, want);
}
