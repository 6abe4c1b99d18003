//! The report as `anseroids reproduce` builds it (the paper's sections; the studies have their
//! own tests): built once, with every seed the rate claims count (the scenario tests use the
//! same seeds and the same checks, `sim::checks`), then read by each test.

use paper::{render, Report, Section, StudyContext, Verdict, GUARDED};
use std::sync::OnceLock;

struct Built {
    dir: tempfile::TempDir,
    sections: Vec<Section>,
}

fn built() -> &'static Built {
    static B: OnceLock<Built> = OnceLock::new();
    B.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let ctx = StudyContext {
            out: dir.path().to_path_buf(),
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            config_dir: repo_files::config_dir(),
        };
        let sections = paper::sections(&ctx).expect("the report's sections");
        Built { dir, sections }
    })
}

fn claim(id: &str) -> &'static paper::Claim {
    built()
        .sections
        .iter()
        .flat_map(|s| &s.claims)
        .find(|c| c.id == id)
        .unwrap_or_else(|| panic!("no claim {id}"))
}

#[test]
fn every_claim_a_scenario_test_guards_is_reproduced_or_departs_as_that_test_asserts() {
    // The scenario tests assert these checks pass on the same runs; the report must then say
    // reproduced (or departs, naming our settings), never differs.
    for (id, test) in GUARDED {
        let c = claim(id);
        assert!(
            matches!(c.verdict, Verdict::Reproduced | Verdict::Departs(_)),
            "{id} ({test}): {:?}, ours: {}",
            c.verdict,
            c.ours
        );
        if let Verdict::Departs(why) = &c.verdict {
            assert!(why.contains("ours") && why.contains("ρ"), "{id}: {why}");
        }
    }
}

#[test]
fn claim_ids_are_unique_and_every_claim_has_the_papers_value_ours_and_a_command() {
    let mut ids: Vec<&str> = Vec::new();
    for c in built().sections.iter().flat_map(|s| &s.claims) {
        assert!(!ids.contains(&c.id.as_str()), "duplicate {}", c.id);
        ids.push(&c.id);
        assert!(
            !c.claim.is_empty() && !c.paper.is_empty() && !c.ours.is_empty(),
            "{c:?}"
        );
        assert!(
            ["anseroids ", "cargo ", "python "]
                .iter()
                .any(|p| c.command.starts_with(p)),
            "{}: {}",
            c.id,
            c.command
        );
        assert!(!c.ours.contains("NaN"), "{}: {}", c.id, c.ours);
    }
}

#[test]
fn every_figure_the_report_links_is_a_png_in_its_folder() {
    let b = built();
    let mut n = 0;
    for f in b.sections.iter().flat_map(|s| &s.figures) {
        let bytes = std::fs::read(b.dir.path().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(bytes.starts_with(&plots::PNG_SIGNATURE), "{f} is not a PNG");
        n += 1;
    }
    assert!(n >= 10, "only {n} figures");
}

#[test]
fn the_three_open_questions_are_answered_with_figures() {
    for id in ["q_paper_method", "q_table1_constant", "q_front_speed"] {
        let s = built()
            .sections
            .iter()
            .find(|s| s.id == id)
            .unwrap_or_else(|| panic!("no section {id}"));
        assert!(s.body.starts_with("Answer: "), "{id}: {}", s.body);
        assert!(!s.figures.is_empty() && !s.claims.is_empty(), "{id}");
    }
    // A: the paper's formulation is run on both line-abreast scenarios over seeds 1–12.
    for id in ["q_a.testbed5", "q_a.flock11"] {
        assert!(claim(id).ours.contains("of 12"), "{}", claim(id).ours);
    }
}

#[test]
fn no_single_constant_maps_our_table_one_onto_the_papers() {
    // docs/paper_table1.md: the six ratios paper / ours differ row by row (12.6 / 10.7,
    // 30 / 0.9, 6.6 / 9.0 at the time of writing), and the σ each row asks for differ.
    assert_eq!(claim("table1.constant").verdict, Verdict::Differs);
    assert_eq!(claim("table1.sigma").verdict, Verdict::Differs);
}

#[test]
fn report_md_counts_each_verdict_and_report_json_holds_every_claim() {
    let b = built();
    let report = Report {
        sections: b.sections.clone(),
        elapsed_s: 12.5,
    };
    let out = tempfile::tempdir().expect("temp dir");
    render::write(&report, out.path()).expect("written");
    let md = std::fs::read_to_string(out.path().join("REPORT.md")).expect("REPORT.md");
    let total: usize = report.sections.iter().map(|s| s.claims.len()).sum();
    let counts = render::counts(&report);
    assert_eq!(counts.iter().map(|c| c.1).sum::<usize>(), total);
    let head = md.lines().nth(2).unwrap_or_default();
    assert!(
        head.contains(&format!("{total} claims")) && head.contains("12.5 s"),
        "{head}"
    );
    for (name, k) in counts {
        assert!(head.contains(&format!("{k} {name}")), "{head}");
    }
    for s in &report.sections {
        assert!(md.contains(&format!("## {}", s.title)), "{}", s.title);
        for f in &s.figures {
            assert!(md.contains(&format!("]({f})")), "{f} not linked");
        }
    }
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.path().join("report.json")).expect("report.json"),
    )
    .expect("valid JSON");
    let claims = json["sections"]
        .as_array()
        .expect("sections")
        .iter()
        .map(|s| s["claims"].as_array().map_or(0, Vec::len))
        .sum::<usize>();
    assert_eq!(claims, total);
}

#[test]
fn every_guarding_test_the_report_names_exists_in_the_scenario_tests() {
    let path = repo_files::path("crates/sim/tests/scenarios.rs");
    let text = std::fs::read_to_string(&path).expect("scenarios.rs");
    for (id, test) in GUARDED {
        let name = test.trim_start_matches("scenarios.rs: ");
        assert!(
            text.contains(&format!("#[test]\nfn {name}()")),
            "{id}: no test {name} in {}",
            path.display()
        );
    }
}
