//! The experiments of the paper's Section 4.1, each a sweep of one parameter of a
//! base configuration, with the paper's figure beside each measured one; each
//! condition is measured with the paper's ALV and with the ALV over matched
//! landmarks.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use crate::{run_batch, BatchSummary, PointSignal, SimConfig};

/// Which parameter an experiment sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Experiment {
    /// Standard deviation of the noise on feature positions, metres.
    Noise,
    /// Fraction of features removed before each projection.
    Occlusion,
    /// Number of extra random features per projection.
    Extra,
    /// Number of features in the world.
    Features,
    /// Number of walls carrying features.
    Walls,
}

impl Experiment {
    /// Its name in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Noise => "noise",
            Self::Occlusion => "occlusion",
            Self::Extra => "extra",
            Self::Features => "features",
            Self::Walls => "walls",
        }
    }

    /// `base` with this experiment's parameter set to `value`.
    pub fn apply(self, base: &SimConfig, value: f64) -> SimConfig {
        let mut c = base.clone();
        match self {
            Self::Noise => c.noise = value,
            Self::Occlusion => c.occlusion = value,
            Self::Extra => c.extra = value as usize,
            Self::Features => c.features = value as usize,
            Self::Walls => c.walls = value as u8,
        }
        c
    }
}

/// One condition of the paper's experiments and what the paper reports for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    /// The parameter swept.
    pub experiment: Experiment,
    /// Its value (metres, fraction or count).
    pub value: f64,
    /// The paper's success rate for this condition as a fraction, where it gives one.
    pub paper: Option<f64>,
    /// How the paper words it, for the table.
    pub paper_text: &'static str,
}

/// Every condition of Section 4.1, in the order of the paper's text.
pub fn paper_conditions() -> Vec<Condition> {
    let c = |experiment, value, paper, paper_text| Condition {
        experiment,
        value,
        paper,
        paper_text,
    };
    use Experiment::*;
    let mut v = vec![
        c(Noise, 0.0, Some(0.9), "90 (sigma <= 0.001 m)"),
        c(Noise, 0.001, Some(0.9), "90 (sigma <= 0.001 m)"),
    ];
    for s in [0.002, 0.005, 0.01, 0.02] {
        v.push(c(Noise, s, None, ""));
    }
    for s in [0.05, 0.1] {
        v.push(c(Noise, s, Some(0.05), "<= 5 (sigma >= 0.05 m)"));
    }
    for i in 0..10 {
        let f = f64::from(i) / 10.0;
        if i == 5 {
            v.push(c(Occlusion, f, Some(0.85), "85"));
        } else {
            v.push(c(Occlusion, f, None, ""));
        }
    }
    for n in [0.0, 10.0, 50.0, 100.0, 200.0, 500.0] {
        v.push(c(Extra, n, None, "robust (no figure)"));
    }
    v.push(c(Features, 20.0, Some(0.65), "50 to 80 (noise-free)"));
    for n in [50.0, 100.0, 200.0] {
        v.push(c(Features, n, None, ""));
    }
    for n in [500.0, 1000.0] {
        v.push(c(Features, n, Some(1.0), "100"));
    }
    v.push(c(Walls, 1.0, None, "worse than more walls"));
    for n in [2.0, 3.0, 4.0] {
        v.push(c(Walls, n, None, ""));
    }
    v
}

/// What one signal measured under one condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SignalFigures {
    /// Measured share of successful runs, 0..1.
    pub success_rate: f64,
    /// Mean steps of the successful runs.
    pub mean_steps: Option<f64>,
    /// Mean path ratio of the successful runs.
    pub mean_path_ratio: Option<f64>,
}

impl From<&BatchSummary> for SignalFigures {
    fn from(s: &BatchSummary) -> Self {
        Self {
            success_rate: s.success_rate,
            mean_steps: s.mean_steps,
            mean_path_ratio: s.mean_path_ratio,
        }
    }
}

/// One measured row of the paper's experiments: the paper's ALV
/// ([`PointSignal::Alv`]) in the top-level figures, the matched ALV beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// The parameter swept.
    pub experiment: Experiment,
    /// Its value (metres, fraction or count).
    pub value: f64,
    /// The ALV's measured share of successful runs, 0..1.
    pub success_rate: f64,
    /// Number of runs (per signal).
    pub runs: usize,
    /// The ALV's mean steps of the successful runs.
    pub mean_steps: Option<f64>,
    /// The ALV's mean path ratio of the successful runs.
    pub mean_path_ratio: Option<f64>,
    /// The paper's success rate, 0..1, where it gives one.
    pub paper: Option<f64>,
    /// The same runs (worlds, starts, goals) homed by [`PointSignal::AlvMatched`].
    pub alv_matched: SignalFigures,
    /// The paper's wording.
    #[serde(skip)]
    pub paper_text: &'static str,
}

/// Runs every condition of `paper_conditions` on `base`, `runs` runs each with
/// either signal (whatever `base.signal` says); `progress(done, total)` is
/// called after each condition.
pub fn run_paper(
    base: &SimConfig,
    runs: usize,
    seed: u64,
    mut progress: impl FnMut(usize, usize),
) -> Vec<PaperRow> {
    let conditions = paper_conditions();
    let total = conditions.len();
    conditions
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            let config = c.experiment.apply(base, c.value);
            let batch = |signal| {
                let config = SimConfig {
                    signal,
                    ..config.clone()
                };
                run_batch(&config, runs, seed)
            };
            let alv = batch(PointSignal::Alv);
            let matched = batch(PointSignal::AlvMatched);
            progress(i + 1, total);
            PaperRow {
                experiment: c.experiment,
                value: c.value,
                success_rate: alv.success_rate,
                runs: alv.runs,
                mean_steps: alv.mean_steps,
                mean_path_ratio: alv.mean_path_ratio,
                paper: c.paper,
                alv_matched: SignalFigures::from(&matched),
                paper_text: c.paper_text,
            }
        })
        .collect()
}

/// The rows as a Markdown table: the ALV's measured success, the matched
/// ALV's beside it, and the paper's; mean steps and path ratio are the ALV's.
pub fn markdown_table(rows: &[PaperRow]) -> String {
    let mut s = String::from(
        "| experiment | value | success % | alv-matched % | paper % | runs | mean steps | path ratio |\n|---|---:|---:|---:|---|---:|---:|---:|\n",
    );
    let opt =
        |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |x| format!("{x:.digits$}"));
    for r in rows {
        let value = match r.experiment {
            Experiment::Noise => format!("{} m", r.value),
            Experiment::Occlusion => format!("{:.0} %", r.value * 100.0),
            _ => format!("{}", r.value),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} | {} | {} | {} | {} |",
            r.experiment.name(),
            value,
            r.success_rate * 100.0,
            r.alv_matched.success_rate * 100.0,
            if r.paper_text.is_empty() {
                "-"
            } else {
                r.paper_text
            },
            r.runs,
            opt(r.mean_steps, 0),
            opt(r.mean_path_ratio, 2),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_cover_the_papers_ranges() {
        let c = paper_conditions();
        let values = |e: Experiment| -> Vec<f64> {
            c.iter()
                .filter(|x| x.experiment == e)
                .map(|x| x.value)
                .collect()
        };
        let noise = values(Experiment::Noise);
        assert_eq!((noise[0], *noise.last().unwrap()), (0.0, 0.1));
        let occ = values(Experiment::Occlusion);
        assert_eq!((occ[0], *occ.last().unwrap()), (0.0, 0.9));
        let feat = values(Experiment::Features);
        assert_eq!((feat[0], *feat.last().unwrap()), (20.0, 1000.0));
        assert_eq!(values(Experiment::Walls), vec![1.0, 2.0, 3.0, 4.0]);
        assert!(!values(Experiment::Extra).is_empty());
        for x in &c {
            x.experiment
                .apply(&SimConfig::paper(), x.value)
                .validate()
                .unwrap();
        }
    }

    #[test]
    fn the_table_shows_both_signals_beside_the_paper() {
        let figures = |success_rate| SignalFigures {
            success_rate,
            mean_steps: Some(190.6),
            mean_path_ratio: Some(2.171),
        };
        let alv = figures(0.165);
        let row = PaperRow {
            experiment: Experiment::Occlusion,
            value: 0.5,
            success_rate: alv.success_rate,
            runs: 200,
            mean_steps: alv.mean_steps,
            mean_path_ratio: alv.mean_path_ratio,
            paper: Some(0.85),
            alv_matched: figures(1.0),
            paper_text: "85",
        };
        let table = markdown_table(&[row]);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(
            lines[0],
            "| experiment | value | success % | alv-matched % | paper % | runs | mean steps | path ratio |"
        );
        assert_eq!(
            lines[2],
            "| occlusion | 50 % | 16.5 | 100.0 | 85 | 200 | 191 | 2.17 |"
        );
    }
}
