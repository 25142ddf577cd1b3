//! The effect language as the book's chapter sketches it (`book/src/effects.md`, its first
//! TOML block): the sketch is an effect file the parser takes, and the alternatives its
//! comments list (stages, parameter types, target formats, pass kinds, views, updates) are
//! the tables the parser uses, so the page cannot drift from the language.

mod common;

use std::sync::Arc;

use common::repo;
use downpour_dsl::effect::{EffectParamType, EffectStage, PassKind, TargetFormat, Update, View};
use downpour_dsl::SourceFile;

fn sketch() -> String {
    let text = std::fs::read_to_string(repo().join("book/src/effects.md")).unwrap();
    let start = text.find("```toml\n").expect("effects.md has a TOML block") + "```toml\n".len();
    text[start..start + text[start..].find("```").unwrap()].to_owned()
}

/// The comment on the line of `key = `, after the `#`.
fn comment_of<'a>(sketch: &'a str, key: &str) -> &'a str {
    let line = sketch.lines().find(|l| l.trim_start().starts_with(key)).unwrap_or_else(|| panic!("no `{key}` line"));
    line.split_once('#').map_or("", |(_, c)| c.trim())
}

fn words(list: &str) -> Vec<String> {
    list.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|w| !w.is_empty())
        .map(str::to_owned)
        .collect()
}

#[test]
fn the_chapters_sketch_is_an_effect_and_lists_the_languages_tables() {
    let sketch = sketch();
    // `NAME` stands for a resource's name.
    let concrete = sketch.replace("[targets.NAME]", "[targets.soft]").replace("[buffers.NAME]", "[buffers.sparks]");
    let file = Arc::new(SourceFile::new("sketch.effect.toml", "book/src/effects.md", concrete));
    downpour_dsl::effect_parse::parse_effect(file).unwrap_or_else(|d| panic!("the sketch is not an effect:\n{d}"));

    let stages: Vec<&str> = EffectStage::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(words(comment_of(&sketch, "stage =").split(':').next().unwrap()), stages, "stages");
    let types: Vec<&str> = EffectParamType::ALL.iter().map(|t| t.name()).collect();
    assert_eq!(words(comment_of(&sketch, "# types:").trim_start_matches("types:")), types, "parameter types");
    let formats: Vec<&str> = TargetFormat::ALL.iter().map(|f| f.name()).collect();
    assert_eq!(words(comment_of(&sketch, "format =")), formats, "target formats");
    assert_eq!(words(comment_of(&sketch, "kind =")), PassKind::NAMES, "pass kinds");
    for view in View::ALL {
        assert!(
            sketch.contains(&format!(" {} ", view.name()))
                || sketch.contains(&format!("({} ", view.name()))
                || sketch.contains(&format!("| {}:", view.name())),
            "view `{}` is not listed",
            view.name()
        );
    }
    for update in Update::NAMES {
        assert!(sketch.contains(&format!("\"{update}\"")), "update `{update}` is not listed");
    }
}
