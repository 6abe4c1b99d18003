//! The report's data: sections of claims, each with the paper's value, ours, the command
//! that measures it and a verdict; rendered as `REPORT.md` and `report.json`.

use serde::Serialize;

/// How our measurement compares with the paper's claim.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "verdict", content = "departure", rename_all = "snake_case")]
pub enum Verdict {
    /// Our figure agrees with the paper's (within the tolerance the claim states).
    Reproduced,
    /// Same setting as the paper, a different figure.
    Differs,
    /// Reproduced only with a setting of ours that the paper does not have (named).
    Departs(String),
    /// The paper gives no figure (its future work): ours is a measurement, not a comparison.
    Measured,
}

/// One claim, measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// Stable identifier (tests and docs/reproduction.md refer to it), e.g. `table1.ratio`.
    pub id: String,
    /// The claim in words, e.g. "the rear agent's total cost is 4.4x the front's".
    pub claim: String,
    /// The paper's value, as the paper states it ("–" when it states none).
    pub paper: String,
    /// Ours, with units.
    pub ours: String,
    /// The command that measures it from a fresh clone.
    pub command: String,
    pub verdict: Verdict,
}

/// One section of the report: a paper result or a future-work study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Section {
    /// Stable identifier, e.g. `fig5` or `study.disturbances`.
    pub id: String,
    pub title: String,
    /// Markdown shown under the title (method, settings, what the figures show).
    pub body: String,
    pub claims: Vec<Claim>,
    /// PNG file names, relative to the report's folder.
    pub figures: Vec<String>,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Report {
    pub sections: Vec<Section>,
    /// Wall time of the whole reproduction, s.
    pub elapsed_s: f64,
}
