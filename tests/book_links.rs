//! The book's links hold: every relative link and image of every page under `book/src` (the
//! chapter list in `SUMMARY.md` included) names a file that exists, and a link to `page#anchor`
//! names a heading of that page, by mdBook's rule for heading ids (lowercased, spaces to `-`,
//! only letters, digits, `-` and `_` kept). Links inside code are not links. External links
//! (`http:`, `https:`, `mailto:`) are not followed: the machines have no internet.

use std::path::{Path, PathBuf};

fn book() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src")
}

fn pages(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("read the book's folder") {
        let path = entry.expect("a folder entry").path();
        if path.is_dir() {
            pages(&path, out);
        } else if path.extension().is_some_and(|e| e == "md") {
            out.push(path);
        }
    }
}

/// The text of `md` without fenced code blocks and inline code spans.
fn prose(md: &str) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Drop `inline code`.
        let mut inside = false;
        for c in line.chars() {
            if c == '`' {
                inside = !inside;
            } else if !inside {
                out.push(c);
            }
        }
        out.push('\n');
    }
    out
}

/// The targets of `[text](target)` and `![alt](target)` links in `text`.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let Some(end) = after.find(')') else { break };
        let target = after[..end].split_whitespace().next().unwrap_or("").to_owned();
        if !target.is_empty() {
            out.push(target);
        }
        rest = &after[end..];
    }
    out
}

/// mdBook's id of a heading.
fn heading_id(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            c if c.is_alphanumeric() || c == '_' || c == '-' => Some(c),
            c if c.is_whitespace() => Some('-'),
            _ => None,
        })
        .collect()
}

/// The ids of `md`'s headings outside fenced code (inline code keeps its text, not its ticks).
fn anchors(md: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.push(heading_id(&line.trim_start_matches('#').replace('`', "")));
        }
    }
    out
}

#[test]
fn every_relative_link_and_anchor_of_the_book_resolves() {
    let mut all = Vec::new();
    pages(&book(), &mut all);
    assert!(all.len() > 10, "the book has {} pages", all.len());
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &all {
        let text = std::fs::read_to_string(page).expect("read a page");
        for target in links(&prose(&text)) {
            if target.starts_with("http:") || target.starts_with("https:") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (file, anchor) = target.split_once('#').map_or((target.as_str(), None), |(f, a)| (f, Some(a)));
            let path = if file.is_empty() { page.clone() } else { page.parent().expect("a folder").join(file) };
            let shown = page.strip_prefix(book()).unwrap_or(page).display().to_string();
            if !path.is_file() {
                broken.push(format!("{shown}: `{target}`: no such file"));
                continue;
            }
            if let Some(anchor) = anchor {
                let there = std::fs::read_to_string(&path).unwrap_or_default();
                if !anchors(&there).iter().any(|a| a == anchor) {
                    broken.push(format!("{shown}: `{target}`: no heading with that id"));
                }
            }
        }
    }
    assert!(checked > 50, "only {checked} links checked: the scan misses links");
    assert!(broken.is_empty(), "{} broken links:\n{}", broken.len(), broken.join("\n"));
}

#[test]
fn headings_take_mdbooks_ids() {
    assert_eq!(
        heading_id(" Post: the HDR target's format against banding"),
        "post-the-hdr-targets-format-against-banding"
    );
    assert_eq!(
        heading_id("The mesh convention (what the runtime reads)"),
        "the-mesh-convention-what-the-runtime-reads"
    );
    assert_eq!(links("see [a](b.md#c) and ![x](img.png \"t\")"), ["b.md#c", "img.png"]);
    assert_eq!(prose("a `[x](y)` b\n```\n[p](q)\n```\n"), "a  b\n");
}
