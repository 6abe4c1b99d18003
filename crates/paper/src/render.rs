//! The report on disk: `REPORT.md` (a summary with the verdict counts and the wall time, then
//! a table per section with its figures) and `report.json` (the [`Report`] itself).

use crate::report::{Report, Verdict};
use crate::PaperError;
use std::path::Path;

/// The verdict's name as the tables write it.
pub fn verdict_name(v: &Verdict) -> &'static str {
    match v {
        Verdict::Reproduced => "reproduced",
        Verdict::Differs => "differs",
        Verdict::Departs(_) => "departs",
        Verdict::Measured => "measured",
    }
}

/// How many claims have each verdict, in the order reproduced, departs, differs, measured.
pub fn counts(r: &Report) -> [(&'static str, usize); 4] {
    let mut c = [
        ("reproduced", 0),
        ("departs", 0),
        ("differs", 0),
        ("measured", 0),
    ];
    for claim in r.sections.iter().flat_map(|s| &s.claims) {
        let name = verdict_name(&claim.verdict);
        if let Some(slot) = c.iter_mut().find(|(n, _)| *n == name) {
            slot.1 += 1;
        }
    }
    c
}

/// One line for a terminal: where REPORT.md is, the wall time and the verdict counts.
pub fn summary_line(r: &Report, dir: &Path) -> String {
    let counts = counts(r)
        .iter()
        .map(|(n, k)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "{} in {:.1} s: {counts}",
        dir.join("REPORT.md").display(),
        r.elapsed_s
    )
}

/// A table cell: one line, pipes escaped.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// REPORT.md.
pub fn markdown(r: &Report) -> String {
    let total: usize = r.sections.iter().map(|s| s.claims.len()).sum();
    let c = counts(r);
    let mut md = String::from("# Beaver et al., regenerated: `anseroids reproduce`\n\n");
    md += &format!(
        "**{total} claims: {}.** Wall time {:.1} s. Every figure below was measured by this run \
         (offline simulator, release build); the commands rerun one claim from a clone's root.\n\n",
        c.iter()
            .map(|(n, k)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", "),
        r.elapsed_s
    );
    md += "Verdicts: *reproduced* — our figure agrees with the paper's (within the tolerance the \
           claim states); *departs* — reproduced only with a setting of ours, named; *differs* — \
           same setting, a different figure; *measured* — the paper gives no figure (its future \
           work).\n\n";
    for s in &r.sections {
        let count = |f: fn(&Verdict) -> bool| s.claims.iter().filter(|c| f(&c.verdict)).count();
        let measured = count(|v| matches!(v, Verdict::Measured));
        let k = count(|v| matches!(v, Verdict::Reproduced | Verdict::Departs(_)));
        let compared = s.claims.len() - measured;
        // a study's claims are measurements: "0 of 6 reproduced" would misread them
        let tally = match (compared, measured) {
            (0, m) => format!("{m} measured"),
            (c, 0) => format!("{k} of {c} reproduced or departing"),
            (c, m) => format!("{k} of {c} reproduced or departing, {m} measured"),
        };
        md += &format!("- [{}](#{}) — {tally}\n", s.title, s.id);
    }
    for s in &r.sections {
        md += &format!(
            "\n<a id=\"{}\"></a>\n\n## {}\n\n{}\n\n",
            s.id, s.title, s.body
        );
        if !s.claims.is_empty() {
            md += "| claim | paper | ours | command | verdict |\n|---|---|---|---|---|\n";
            for c in &s.claims {
                let verdict = match &c.verdict {
                    Verdict::Departs(why) => format!("departs ({})", cell(why)),
                    v => verdict_name(v).to_string(),
                };
                md += &format!(
                    "| {} <br>`{}` | {} | {} | `{}` | {verdict} |\n",
                    cell(&c.claim),
                    cell(&c.id),
                    cell(&c.paper),
                    cell(&c.ours),
                    cell(&c.command)
                );
            }
        }
        for f in &s.figures {
            md += &format!("\n![{f}]({f})\n");
        }
    }
    md
}

/// Writes `dir/REPORT.md` and `dir/report.json`.
pub fn write(r: &Report, dir: &Path) -> Result<(), PaperError> {
    std::fs::create_dir_all(dir).map_err(|source| PaperError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let io = |path: std::path::PathBuf| move |source| PaperError::Io { path, source };
    let md = dir.join("REPORT.md");
    std::fs::write(&md, markdown(r)).map_err(io(md.clone()))?;
    let json = dir.join("report.json");
    let text = serde_json::to_string_pretty(r)
        .map_err(|e| std::io::Error::other(e.to_string()))
        .map_err(io(json.clone()))?;
    std::fs::write(&json, text + "\n").map_err(io(json.clone()))?;
    Ok(())
}
