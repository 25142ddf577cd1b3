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

/// Every `{{#include PATH}}` of the book (mdBook's file inclusion, in code blocks too) names a
/// file that exists; a line range (`PATH:N:M`, `PATH:N:`, `PATH::M`, `PATH:N`) lies within the
/// file and is not empty; an anchor (`PATH:NAME`) is opened and closed in the file
/// (`ANCHOR: NAME`, `ANCHOR_END: NAME`). mdBook renders a missing anchor as nothing and a
/// wrong range as a short or empty excerpt, without failing the build.
#[test]
fn every_include_of_the_book_names_lines_that_exist() {
    let mut files = Vec::new();
    pages(&book(), &mut files);
    let mut problems = Vec::new();
    let mut checked = 0;
    for page in &files {
        let text = std::fs::read_to_string(page).expect("read a page");
        for (at, _) in text.match_indices("{{#include ") {
            let Some(end) = text[at..].find("}}") else { continue };
            let spec = text[at + "{{#include ".len()..at + end].trim();
            let (path, selector) = spec.split_once(':').map_or((spec, None), |(p, s)| (p, Some(s)));
            let file = page.parent().expect("a page's folder").join(path);
            let shown = format!("{}: {{{{#include {spec}}}}}", page.strip_prefix(book()).unwrap_or(page).display());
            let Ok(body) = std::fs::read_to_string(&file) else {
                problems.push(format!("{shown}: no file {}", file.display()));
                continue;
            };
            checked += 1;
            let lines = body.lines().count();
            let number = |s: &str| if s.is_empty() { Ok(None) } else { s.parse::<usize>().map(Some) };
            match selector {
                None => {}
                Some(sel) if sel.split(':').all(|p| p.is_empty() || p.parse::<usize>().is_ok()) => {
                    let mut parts = sel.split(':');
                    let from = number(parts.next().unwrap_or("")).unwrap_or(None).unwrap_or(1);
                    let single = !sel.contains(':');
                    let to = if single { Some(from) } else { number(parts.next().unwrap_or("")).unwrap_or(None) };
                    let to = to.unwrap_or(lines);
                    if from == 0 || from > lines || to > lines || to < from {
                        problems.push(format!("{shown}: lines {from} to {to} of a file of {lines}"));
                    }
                }
                Some(anchor) => {
                    let marks = |mark: &str| {
                        body.lines().any(|l| l.split(mark).nth(1).is_some_and(|name| name.trim() == anchor))
                    };
                    if !marks("ANCHOR:") || !marks("ANCHOR_END:") {
                        problems.push(format!("{shown}: no anchor `{anchor}` opened and closed in {}", file.display()));
                    }
                }
            }
        }
    }
    assert!(checked >= 10, "only {checked} includes found");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
