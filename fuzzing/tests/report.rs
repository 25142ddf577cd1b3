//! `book/src/reports/reliability.md` holds two generated tables: the fuzz runs and the limits.
//! This test regenerates them and compares (`DOWNPOUR_BLESS=1` rewrites them), and holds the
//! fuzz runs to the floor of a million executions a target.

use downpour_fuzzing::report::{fill, fuzz_table, limits_table, read_runs};
use downpour_fuzzing::{repository, TARGETS};

#[test]
fn the_reliability_report_holds_the_fuzz_runs_and_the_limits_as_they_are() {
    let root = repository();
    let page_path = root.join("book/src/reports/reliability.md");
    let page = std::fs::read_to_string(&page_path).unwrap();
    let runs = read_runs(&std::fs::read_to_string(root.join("book/src/reports/data/fuzz.tsv")).unwrap()).unwrap();
    for (name, _) in TARGETS {
        let run = runs.iter().find(|r| r.target == name).unwrap_or_else(|| panic!("no fuzz run of `{name}`"));
        assert!(run.executions >= 1_000_000, "`{name}` ran {} executions, fewer than a million", run.executions);
    }
    let generated = fill(&page, "fuzz", &fuzz_table(&runs, &root.join("fuzz")))
        .and_then(|p| fill(&p, "limits", &limits_table()))
        .expect("the page has its fuzz and limits markers");
    let page = if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&page_path, &generated).unwrap();
        generated.clone()
    } else {
        page
    };
    assert!(page == generated, "reliability.md's tables are stale; rerun with DOWNPOUR_BLESS=1 and review");
}
