//! The Monte-Carlo comparison of methods: the same sampled starts under every method, run in
//! parallel, aggregated per method and shape.

use super::envelope::{Envelope, Start, StudyScene};
use super::markdown::{Table, sig};
use super::statistics::Quantiles;
use super::{OutputDir, StudyError, plot};
use crate::control::Method;
use crate::servo::StopCause;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How a run ended, for grouping: the servo's stop cause, or one of the two ways a run does not
/// get going. Written in `study.json` as its label (`"converged"`, `"object lost"`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Category {
    /// The servo ran and stopped for this cause ([`StopCause::Converged`] on success).
    Stop(StopCause),
    /// The method does not apply to the trial's target (point servoing on a target without
    /// corners): neither a success nor a failure.
    NotApplicable,
    /// The run could not be set up (teaching failed, an unreachable pose, ...).
    SetUpError,
}

impl Category {
    /// The label reports and `study.json` use.
    pub fn label(&self) -> &'static str {
        match self {
            Category::Stop(c) => c.label(),
            Category::NotApplicable => "not applicable",
            Category::SetUpError => "set-up error",
        }
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

impl From<Category> for String {
    fn from(c: Category) -> String {
        c.label().to_string()
    }
}

impl TryFrom<String> for Category {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        [Category::NotApplicable, Category::SetUpError]
            .into_iter()
            .chain(StopCause::ALL.into_iter().map(Category::Stop))
            .find(|c| c.label() == s)
            .ok_or_else(|| format!("unknown outcome category {s:?}"))
    }
}

/// How one closed-loop run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The law reported convergence.
    pub converged: bool,
    /// How the run ended, for grouping.
    pub category: Category,
    /// The full reason, as the loop gave it.
    pub reason: String,
    /// Iterations run.
    pub iterations: u32,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Final camera position error against the taught pose (m), when the loop got that far.
    pub final_translation_m: Option<f64>,
    /// Final camera rotation error against the taught pose (deg).
    pub final_rotation_deg: Option<f64>,
}

/// What a study needs from a closed-loop simulator. Implementations must be deterministic: the
/// same arguments give the same outcome, whatever thread runs them.
pub trait TrialRunner: Sync {
    /// The scene of a shape (true camera, target outline, taught distance).
    fn scene(&self, shape: &str) -> Result<StudyScene, StudyError>;
    /// Whether a start can be set up (e.g. reached by inverse kinematics); returns the numbers
    /// the runner needs to set it up again (e.g. joint angles), or why it cannot.
    fn admit(&self, shape: &str, start: &Start) -> Result<Vec<f64>, String>;
    /// Runs one servo from the start with the given method and noise seed.
    fn run(&self, shape: &str, method: Method, start: &Start, setup: &[f64], seed: u64) -> Outcome;
    /// A scenario file (TOML) that `ibvs run` replays the same run from, if the runner has one.
    fn replay(&self, _shape: &str, _method: Method, _setup: &[f64], _seed: u64) -> Option<String> {
        None
    }
}

/// The replayable scenario file of a failed run: `failed/<method>-<trial>.toml` in the report.
pub(crate) fn replay_file(method: Method, trial: usize) -> String {
    format!("failed/{}-{trial}.toml", method.name())
}

/// The first failed run of every method and failure category: `(method, category, trial)`.
pub(crate) fn failure_examples(r: &StudyReport) -> Vec<(Method, String, usize)> {
    let mut out: Vec<(Method, String, usize)> = Vec::new();
    for &m in &r.config.methods {
        for t in &r.trials {
            for o in t.outcomes.iter().filter(|o| o.method == m) {
                let c = o.outcome.category;
                if !o.outcome.converged
                    && c != Category::NotApplicable
                    && !out.iter().any(|(om, oc, _)| *om == m && oc == c.label())
                {
                    out.push((m, c.label().to_string(), t.index));
                }
            }
        }
    }
    out
}

/// Writes the scenario file of every failed run (`failed/<method>-<trial>.toml`) that the runner can replay.
/// Returns how many were written.
pub fn write_replays(
    r: &StudyReport,
    runner: &dyn TrialRunner,
    out: &OutputDir,
) -> Result<usize, StudyError> {
    let mut n = 0;
    for t in &r.trials {
        for o in &t.outcomes {
            if o.outcome.converged || o.outcome.category == Category::NotApplicable {
                continue;
            }
            if let Some(text) = runner.replay(&t.shape, o.method, &t.setup, t.seed) {
                if n == 0 {
                    std::fs::create_dir_all(out.dir().join("failed"))
                        .map_err(|e| StudyError::Measurement(format!("creating failed/: {e}")))?;
                }
                out.write(&replay_file(o.method, t.index), &text)?;
                n += 1;
            }
        }
    }
    Ok(n)
}

/// The most trials a study takes: at about a tenth of a second a run, 100,000 trials of the
/// four methods are half a day on 8 cores; more is a typo.
pub const MAX_TRIALS: usize = 100_000;

/// The most runs (trials x methods) a study takes.
pub const MAX_RUNS: usize = 400_000;

/// The memory a run takes until the report is written, counted against the memory budget
/// ([`crate::vision::MemoryBudget`]): its outcome record (about 200 bytes with its category
/// and reason), its trial's start, and its rows in the report's JSON, CSV and Markdown, which
/// are built in memory (about 1 KB), with a margin.
pub const BYTES_PER_RUN: u64 = 2048;

/// The parameters of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyConfig {
    /// Number of trials (starts); trial `i` uses shape `shapes[i % shapes.len()]`.
    pub trials: usize,
    /// Seed of the start sampling and of the per-trial noise seeds.
    pub seed: u64,
    /// Methods compared, each on every trial.
    pub methods: Vec<Method>,
    /// Shapes used.
    pub shapes: Vec<String>,
    /// The sampled envelope.
    pub envelope: Envelope,
    /// A converged run counts as accurate when its final camera position error is at most
    /// this (m) ...
    pub accurate_translation_m: f64,
    /// ... and its rotation error at most this (deg).
    pub accurate_rotation_deg: f64,
}

impl StudyConfig {
    /// Range checks, with the offending parameter named.
    pub fn validate(&self) -> Result<(), StudyError> {
        let bad = |key: &str, value: String, reason: &str| StudyError::Parameter {
            key: key.into(),
            value,
            reason: reason.into(),
        };
        if self.trials == 0 {
            return Err(bad("trials", "0".into(), "must be at least 1"));
        }
        if self.trials > MAX_TRIALS {
            return Err(bad(
                "trials",
                self.trials.to_string(),
                &format!("must be at most {MAX_TRIALS}"),
            ));
        }
        if self.methods.is_empty() {
            return Err(bad("methods", String::new(), "name at least one method"));
        }
        if self.shapes.is_empty() {
            return Err(bad("shapes", String::new(), "name at least one shape"));
        }
        for (i, m) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(m) {
                return Err(bad("methods", m.name().into(), "listed twice"));
            }
        }
        for (i, s) in self.shapes.iter().enumerate() {
            if self.shapes[..i].contains(s) {
                return Err(bad("shapes", s.clone(), "listed twice"));
            }
        }
        // Checked before any work: the starts and outcomes of every run are held until the
        // report is written.
        let runs = self.trials.saturating_mul(self.methods.len());
        let runs_text = || {
            format!(
                "{} ({} trials x {} methods)",
                runs,
                self.trials,
                self.methods.len()
            )
        };
        if runs > MAX_RUNS {
            return Err(bad(
                "trials",
                runs_text(),
                &format!("a study makes at most {MAX_RUNS} runs"),
            ));
        }
        let budget = crate::vision::MemoryBudget::from_env()
            .map_err(|e| StudyError::Measurement(e.to_string()))?;
        let needed = (runs as u64).saturating_mul(BYTES_PER_RUN);
        if needed > budget.bytes() {
            return Err(bad(
                "trials",
                runs_text(),
                &format!(
                    "{runs} runs need about {needed} bytes ({BYTES_PER_RUN} a run), above the \
                     memory budget of {} bytes ({})",
                    budget.bytes(),
                    crate::vision::MemoryBudget::ENV
                ),
            ));
        }
        self.envelope.validate()
    }
}

/// One trial: its start and every method's outcome from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Trial index.
    pub index: usize,
    /// Shape.
    pub shape: String,
    /// The sampled start.
    pub start: Start,
    /// The runner's set-up numbers (e.g. initial joint angles, rad).
    pub setup: Vec<f64>,
    /// Noise seed of the trial (shared by every method).
    pub seed: u64,
    /// Outcome per method, in the order of the configuration's methods.
    pub outcomes: Vec<MethodOutcome>,
}

/// One method's outcome on a trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodOutcome {
    /// The method.
    pub method: Method,
    /// How the run ended.
    #[serde(flatten)]
    pub outcome: Outcome,
}

/// Aggregate of one method on one shape (or on all shapes, `shape = "all"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodShapeSummary {
    /// Method.
    pub method: Method,
    /// Shape, or `"all"`.
    pub shape: String,
    /// Trials run.
    pub trials: usize,
    /// Runs that converged.
    pub converged: usize,
    /// Runs where the method does not apply (point servoing on a target without corners):
    /// neither converged nor failed.
    #[serde(default)]
    pub not_applicable: usize,
    /// `converged / (trials - not_applicable)` (0 when the method applies to no trial).
    pub success_rate: f64,
    /// Trials whose start sees the whole target (every corner) inside the image.
    #[serde(default)]
    pub whole_target_visible: usize,
    /// Of those, the runs that converged.
    #[serde(default)]
    pub whole_target_visible_converged: usize,
    /// Converged runs within the accuracy bounds of the configuration.
    pub accurate: usize,
    /// Iterations to converge (converged runs).
    pub iterations: Option<Quantiles>,
    /// Simulated time to converge (s, converged runs).
    pub sim_time_s: Option<Quantiles>,
    /// Final camera position error (mm, converged runs).
    pub final_translation_mm: Option<Quantiles>,
    /// Final camera rotation error (deg, converged runs).
    pub final_rotation_deg: Option<Quantiles>,
    /// Failed runs by category.
    pub failures: BTreeMap<String, usize>,
}

/// The whole study: what was run, the aggregates and every trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyReport {
    /// The command that regenerates this report.
    pub command: String,
    /// The parameters.
    pub config: StudyConfig,
    /// Aggregates per method and shape, then per method over all shapes.
    pub summary: Vec<MethodShapeSummary>,
    /// Every trial.
    pub trials: Vec<TrialRecord>,
}

/// Noise seed of trial `index`: a fixed mix of the study seed and the index (splitmix64), so
/// neighbouring studies and trials do not share noise.
pub fn trial_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Samples the starts, runs every method on every trial in parallel (`on_run_done` is called
/// once per finished run, from any thread, e.g. to advance a progress bar) and aggregates.
/// The report depends only on the configuration and the runner, not on the thread count.
pub fn run_study(
    config: &StudyConfig,
    runner: &dyn TrialRunner,
    command: &str,
    on_run_done: &(dyn Fn() + Sync),
) -> Result<StudyReport, StudyError> {
    config.validate()?;
    let mut scenes = BTreeMap::new();
    for shape in &config.shapes {
        scenes.insert(shape.clone(), runner.scene(shape)?);
    }
    // Starts first (cheap, and every method must share them), in parallel too: IK may be slow.
    let starts: Vec<(usize, String, Start, Vec<f64>)> = (0..config.trials)
        .into_par_iter()
        .map(|i| {
            let shape = &config.shapes[i % config.shapes.len()];
            let (start, setup) =
                config
                    .envelope
                    .sample(&scenes[shape], config.seed, i, shape, |s| {
                        runner.admit(shape, s)
                    })?;
            Ok((i, shape.clone(), start, setup))
        })
        .collect::<Result<_, StudyError>>()?;
    let jobs: Vec<(usize, Method)> = (0..config.trials)
        .flat_map(|i| config.methods.iter().map(move |&m| (i, m)))
        .collect();
    let outcomes: Vec<Outcome> = jobs
        .par_iter()
        .map(|&(i, m)| {
            let (_, shape, start, setup) = &starts[i];
            let o = runner.run(shape, m, start, setup, trial_seed(config.seed, i));
            on_run_done();
            o
        })
        .collect();
    let mut trials: Vec<TrialRecord> = starts
        .into_iter()
        .map(|(index, shape, start, setup)| TrialRecord {
            index,
            shape,
            start,
            setup,
            seed: trial_seed(config.seed, index),
            outcomes: Vec::with_capacity(config.methods.len()),
        })
        .collect();
    for (&(i, method), outcome) in jobs.iter().zip(outcomes) {
        trials[i].outcomes.push(MethodOutcome { method, outcome });
    }
    let summary = summarize(config, &trials);
    Ok(StudyReport {
        command: command.into(),
        config: config.clone(),
        summary,
        trials,
    })
}

/// Aggregates per method and shape, then per method over all shapes.
pub fn summarize(config: &StudyConfig, trials: &[TrialRecord]) -> Vec<MethodShapeSummary> {
    let mut out = Vec::new();
    let all = String::from("all");
    for &method in &config.methods {
        let shapes: Vec<&String> = config.shapes.iter().chain(std::iter::once(&all)).collect();
        for shape in shapes {
            let picked: Vec<(&TrialRecord, &Outcome)> = trials
                .iter()
                .filter(|t| shape == &all || &t.shape == shape)
                .flat_map(|t| t.outcomes.iter().map(move |o| (t, o)))
                .filter(|(_, o)| o.method == method)
                .map(|(t, o)| (t, &o.outcome))
                .collect();
            let runs: Vec<&Outcome> = picked.iter().map(|p| p.1).collect();
            let mut s = summarize_runs(config, method, shape, &runs);
            let whole: Vec<&Outcome> = picked
                .iter()
                .filter(|(t, _)| t.start.visible_fraction >= 1.0 - 1e-9)
                .map(|p| p.1)
                .collect();
            s.whole_target_visible = whole.len();
            s.whole_target_visible_converged = whole.iter().filter(|o| o.converged).count();
            out.push(s);
        }
    }
    out
}

fn summarize_runs(
    config: &StudyConfig,
    method: Method,
    shape: &str,
    runs: &[&Outcome],
) -> MethodShapeSummary {
    let ok: Vec<&&Outcome> = runs.iter().filter(|o| o.converged).collect();
    let pick = |f: &dyn Fn(&Outcome) -> Option<f64>| -> Vec<f64> {
        ok.iter().filter_map(|o| f(o)).collect()
    };
    let mut failures = BTreeMap::new();
    let not_applicable = runs
        .iter()
        .filter(|o| o.category == Category::NotApplicable)
        .count();
    for o in runs
        .iter()
        .filter(|o| !o.converged && o.category != Category::NotApplicable)
    {
        *failures.entry(o.category.label().to_string()).or_insert(0) += 1;
    }
    let applicable = runs.len() - not_applicable;
    let accurate = ok
        .iter()
        .filter(|o| {
            matches!((o.final_translation_m, o.final_rotation_deg), (Some(t), Some(r))
                if t <= config.accurate_translation_m && r <= config.accurate_rotation_deg)
        })
        .count();
    MethodShapeSummary {
        method,
        shape: shape.into(),
        trials: runs.len(),
        converged: ok.len(),
        not_applicable,
        success_rate: if applicable == 0 {
            0.0
        } else {
            ok.len() as f64 / applicable as f64
        },
        whole_target_visible: 0,
        whole_target_visible_converged: 0,
        accurate,
        iterations: Quantiles::of(&pick(&|o| Some(f64::from(o.iterations)))),
        sim_time_s: Quantiles::of(&pick(&|o| Some(o.sim_time_s))),
        final_translation_mm: Quantiles::of(&pick(&|o| o.final_translation_m.map(|t| t * 1e3))),
        final_rotation_deg: Quantiles::of(&pick(&|o| o.final_rotation_deg)),
        failures,
    }
}

/// Colour of a method in every plot (RGB), listed in the report's legend.
pub fn method_colour(m: Method) -> (u8, u8, u8) {
    match m {
        Method::Thesis => (31, 119, 180),
        Method::Tahri => (255, 127, 14),
        Method::Points => (44, 160, 44),
        Method::PointsIdeal => (148, 103, 189),
    }
}

fn colour_name(m: Method) -> &'static str {
    match m {
        Method::Thesis => "blue",
        Method::Tahri => "orange",
        Method::Points => "green",
        Method::PointsIdeal => "purple",
    }
}

/// The Markdown report.
pub fn render_markdown(r: &StudyReport) -> String {
    let c = &r.config;
    let e = &c.envelope;
    let mut md = String::from("# Monte-Carlo comparison of servo methods\n\n");
    md += &format!("Regenerate with:\n\n```sh\n{}\n```\n\n", r.command);
    md += &format!(
        "{} trials (shapes {} in turn), seed {}, every method on the same starts. Envelope \
         (see `docs/study.md`): distance {}..{} x the taught distance, lateral offset up to {} \
         of the half-footprint, tilt up to {} deg, roll up to +-{} deg, at least {} of the target \
         visible.\n\n",
        c.trials,
        c.shapes.join(", "),
        c.seed,
        e.distance_min,
        e.distance_max,
        e.lateral,
        e.max_tilt_deg,
        e.max_roll_deg,
        e.min_visible
    );
    let partial = r
        .trials
        .iter()
        .filter(|t| t.start.visible_fraction < 1.0 - 1e-9)
        .count();
    md += &format!(
        "{partial} of {} starts see the target only partly.\n\n",
        r.trials.len()
    );
    md += "## Success and accuracy\n\n";
    md += &format!(
        "`accurate`: converged with a final camera pose error of at most {} mm and {} deg.\n\n",
        sig(c.accurate_translation_m * 1e3, 3),
        sig(c.accurate_rotation_deg, 3)
    );
    let mut t = Table::new(&[
        "method",
        "shape",
        "trials",
        "converged",
        "not applicable",
        "success",
        "accurate",
        "iterations (median / p90 / max)",
        "sim. time s (median / p90)",
    ]);
    for s in &r.summary {
        t.row(vec![
            s.method.name().into(),
            s.shape.clone(),
            s.trials.to_string(),
            s.converged.to_string(),
            s.not_applicable.to_string(),
            if s.not_applicable == s.trials {
                "n/a".into()
            } else {
                format!("{:.1} %", 100.0 * s.success_rate)
            },
            s.accurate.to_string(),
            median_p90_max(&s.iterations),
            median_p90(&s.sim_time_s),
        ]);
    }
    md += &t.render();
    md += "\n## Final pose error of the converged runs\n\n";
    let mut t = Table::new(&[
        "method",
        "shape",
        "translation mm (median / p90 / max)",
        "rotation deg (median / p90 / max)",
    ]);
    for s in &r.summary {
        t.row(vec![
            s.method.name().into(),
            s.shape.clone(),
            median_p90_max(&s.final_translation_mm),
            median_p90_max(&s.final_rotation_deg),
        ]);
    }
    md += &t.render();
    md += "\n## Failure reasons\n\n";
    let mut t = Table::new(&["method", "shape", "reason", "runs"]);
    let mut any = false;
    for s in r.summary.iter().filter(|s| s.shape != "all") {
        for (reason, n) in &s.failures {
            any = true;
            t.row(vec![
                s.method.name().into(),
                s.shape.clone(),
                reason.clone(),
                n.to_string(),
            ]);
        }
    }
    md += &if any {
        t.render()
    } else {
        "No run failed.\n".into()
    };
    let na: Vec<String> = r
        .summary
        .iter()
        .filter(|s| s.shape != "all" && s.not_applicable > 0)
        .map(|s| {
            format!(
                "{} on {} ({} runs)",
                s.method.name(),
                s.shape,
                s.not_applicable
            )
        })
        .collect();
    if !na.is_empty() {
        md += &format!(
            "\nNot applicable (neither success nor failure, left out of the success rate): {}. \
             The point methods need a polygon: the date core has no corners, and the star's \
             tips are rounded away by the closing at the taught distance, so its taught mask is \
             no polygon either (`points-ideal` still sees the star's true corners).\n",
            na.join("; ")
        );
    }
    let examples = failure_examples(r);
    if !examples.is_empty() {
        md += "\n### One replayable example per failure\n\n";
        md += "Every failed run's scenario is in `failed/` (the start's joint angles, the \
               method, the trial's noise seed); replay one with `ibvs run FILE --out DIR`.\n\n";
        let mut t = Table::new(&["method", "reason", "trial", "replay"]);
        for (m, c, i) in examples {
            t.row(vec![
                m.name().into(),
                c,
                i.to_string(),
                format!(
                    "`ibvs run {} --out replay-{}-{i}`",
                    replay_file(m, i),
                    m.name()
                ),
            ]);
        }
        md += &t.render();
    }
    md += "\n## Starts that see the whole target\n\n";
    md += "A point method needs every corner in the image: the share of starts that see the \
           whole target (all corners), and the success of each method from those starts.\n\n";
    let mut t = Table::new(&[
        "method",
        "shape",
        "whole target visible at the start",
        "converged from those",
    ]);
    for s in r.summary.iter().filter(|s| s.shape != "all") {
        t.row(vec![
            s.method.name().into(),
            s.shape.clone(),
            format!(
                "{} of {} ({:.0} %)",
                s.whole_target_visible,
                s.trials,
                100.0 * s.whole_target_visible as f64 / s.trials.max(1) as f64
            ),
            s.whole_target_visible_converged.to_string(),
        ]);
    }
    md += &t.render();
    md += "\n## Plots\n\nColours: ";
    md += &c
        .methods
        .iter()
        .map(|&m| format!("{} {}", m.name(), colour_name(m)))
        .collect::<Vec<_>>()
        .join(", ");
    md += ". Each plot is a PNG with an SVG beside it; `report.html` shows them with these tables.\n\n";
    md += "- `success.png`: converged runs (% of trials) per shape (groups, in the order above, \
           then all shapes), one bar per method.\n";
    md += "- `translation_cdf.png`: trials (%) converged with a final camera position error of \
           at most x mm (log x axis); a curve ending below 100 % shows the failures.\n";
    md += "- `iterations_cdf.png`: trials (%) converged within x iterations.\n\n";
    md += "Per-trial starts and outcomes are in `study.json`.\n";
    md
}

/// Writes `study.json`, `report.md` and the plots into `out` (not yet committed).
pub fn write_report(r: &StudyReport, out: &OutputDir) -> Result<(), StudyError> {
    out.write_json("study.json", r)?;
    let md = render_markdown(r);
    out.write("report.md", &md)?;
    let mut groups: Vec<String> = r.config.shapes.clone();
    groups.push("all".into());
    let series: Vec<plot::Series> = r
        .config
        .methods
        .iter()
        .map(|&m| plot::Series {
            label: m.name().to_string(),
            colour: method_colour(m),
            values: groups
                .iter()
                .map(|g| {
                    r.summary
                        .iter()
                        .find(|s| s.method == m && &s.shape == g)
                        .map_or(0.0, |s| 100.0 * s.success_rate)
                })
                .collect(),
        })
        .collect();
    let dir = out.dir().to_path_buf();
    let name = format!(
        "ibvs study ({} trials, seed {})",
        r.config.trials, r.config.seed
    );
    let success_title = format!("{name}: success rate per shape");
    plot::bars(
        &dir,
        "success",
        plot::Titles {
            title: &success_title,
            x: "target shape",
            y: "converged runs (% of trials)",
        },
        &groups,
        &series,
        (0.0, 100.0),
    )?;
    let per_method = |f: &dyn Fn(&Outcome) -> Option<f64>| -> Vec<plot::Series> {
        r.config
            .methods
            .iter()
            .map(|&m| plot::Series {
                label: m.name().to_string(),
                colour: method_colour(m),
                values: r
                    .trials
                    .iter()
                    .flat_map(|t| t.outcomes.iter())
                    .filter(|o| o.method == m)
                    .map(|o| {
                        if o.outcome.converged {
                            f(&o.outcome).unwrap_or(f64::INFINITY)
                        } else {
                            f64::INFINITY
                        }
                    })
                    .collect(),
            })
            .collect()
    };
    let translation_title = format!("{name}: final camera position error");
    plot::cdf(
        &dir,
        "translation_cdf",
        plot::Titles {
            title: &translation_title,
            x: "final camera position error x (mm, log scale)",
            y: "trials converged within x (%)",
        },
        &per_method(&|o| o.final_translation_m.map(|t| (t * 1e3).max(1e-3))),
        true,
    )?;
    let iterations_title = format!("{name}: iterations to converge");
    plot::cdf(
        &dir,
        "iterations_cdf",
        plot::Titles {
            title: &iterations_title,
            x: "iterations x (count)",
            y: "trials converged within x iterations (%)",
        },
        &per_method(&|o| Some(f64::from(o.iterations))),
        false,
    )?;
    let html = crate::report::html::markdown_page(
        &name,
        &md,
        &[
            (
                "success.png",
                "Success rate per shape and method.",
                Some("success.svg"),
            ),
            (
                "translation_cdf.png",
                "Share of trials converged within a final camera position error (failures never reach it).",
                Some("translation_cdf.svg"),
            ),
            (
                "iterations_cdf.png",
                "Share of trials converged within a number of iterations.",
                Some("iterations_cdf.svg"),
            ),
        ],
    );
    out.write("report.html", &html)
}

/// `median / p90 / max` to three significant digits, or `-` when no run contributed.
fn median_p90_max(q: &Option<Quantiles>) -> String {
    q.map_or("-".into(), |q| {
        format!(
            "{} / {} / {}",
            sig(q.median, 3),
            sig(q.p90, 3),
            sig(q.max, 3)
        )
    })
}

/// `median / p90` to three significant digits, or `-` when no run contributed.
fn median_p90(q: &Option<Quantiles>) -> String {
    q.map_or("-".into(), |q| {
        format!("{} / {}", sig(q.median, 3), sig(q.p90, 3))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stand-in for the simulator: converges when the tilt is small.
    struct Toy;
    impl TrialRunner for Toy {
        fn scene(&self, _shape: &str) -> Result<StudyScene, StudyError> {
            Ok(StudyScene {
                width: 320,
                height: 240,
                focal: 500.0,
                u0: 159.5,
                v0: 119.5,
                outline: vec![[-0.05, -0.03], [0.05, -0.03], [0.05, 0.03], [-0.05, 0.03]],
                taught_distance: 0.5,
            })
        }
        fn admit(&self, _shape: &str, start: &Start) -> Result<Vec<f64>, String> {
            Ok(vec![start.distance])
        }
        fn run(&self, _s: &str, m: Method, start: &Start, setup: &[f64], seed: u64) -> Outcome {
            assert_eq!(setup, &[start.distance]);
            let limit = match m {
                Method::Points => 10.0,
                _ => 30.0,
            };
            let converged = start.tilt_deg < limit;
            Outcome {
                converged,
                category: Category::Stop(if converged {
                    StopCause::Converged
                } else {
                    StopCause::IterationCap
                }),
                reason: String::new(),
                iterations: (start.tilt_deg * 10.0) as u32 + (seed % 3) as u32,
                sim_time_s: start.tilt_deg,
                final_translation_m: Some(1e-4 * start.tilt_deg),
                final_rotation_deg: Some(0.01),
            }
        }
    }

    fn config() -> StudyConfig {
        StudyConfig {
            trials: 12,
            seed: 5,
            methods: vec![Method::Thesis, Method::Points],
            shapes: vec!["a".into(), "b".into()],
            envelope: Envelope::default(),
            accurate_translation_m: 0.005,
            accurate_rotation_deg: 1.0,
        }
    }

    #[test]
    fn the_report_page_shows_existing_plots_with_titles_and_legends() {
        let r = run_study(&config(), &Toy, "cmd", &|| {}).unwrap();
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("study");
        let out = OutputDir::create(&dest).unwrap();
        write_report(&r, &out).unwrap();
        out.commit().unwrap();
        let html = std::fs::read_to_string(dest.join("report.html")).unwrap();
        assert!(
            html.contains("<table>"),
            "the report's tables are in the page"
        );
        assert!(crate::report::html::broken_links(&html, &dest).is_empty());
        for stem in ["success", "translation_cdf", "iterations_cdf"] {
            assert!(
                html.contains(&format!("src=\"{stem}.png\"")),
                "{stem} not shown"
            );
            let svg = std::fs::read_to_string(dest.join(format!("{stem}.svg"))).unwrap();
            let texts = crate::report::chart::svg_texts(&svg);
            for want in ["thesis", "points"] {
                assert!(
                    texts.iter().any(|t| t == want),
                    "{stem}: legend {want}: {texts:?}"
                );
            }
            // Axis titles carry a unit in parentheses, and the title names the study.
            assert!(
                texts.iter().filter(|t| t.contains(" (")).count() >= 2,
                "{stem}: {texts:?}"
            );
            assert!(
                texts
                    .iter()
                    .any(|t| t.starts_with("ibvs study (12 trials, seed 5)"))
            );
        }
    }

    #[test]
    fn aggregates_count_every_run_once() {
        let r = run_study(&config(), &Toy, "cmd", &|| {}).unwrap();
        assert_eq!(r.trials.len(), 12);
        assert!(r.trials.iter().all(|t| t.outcomes.len() == 2));
        for s in &r.summary {
            let failed: usize = s.failures.values().sum();
            assert_eq!(s.converged + failed, s.trials);
            assert_eq!(s.trials, if s.shape == "all" { 12 } else { 6 });
        }
        // Points converge only below 10 deg of tilt, the thesis law below 30: never more often.
        let rate = |m| {
            r.summary
                .iter()
                .find(|s| s.method == m && s.shape == "all")
                .unwrap()
        };
        assert!(rate(Method::Points).converged <= rate(Method::Thesis).converged);
    }

    #[test]
    fn bad_parameters_name_the_option() {
        let mut c = config();
        c.trials = 0;
        assert!(
            run_study(&c, &Toy, "", &|| {})
                .unwrap_err()
                .to_string()
                .contains("trials")
        );
        let mut c = config();
        c.methods = vec![Method::Tahri, Method::Tahri];
        assert!(
            run_study(&c, &Toy, "", &|| {})
                .unwrap_err()
                .to_string()
                .contains("methods")
        );
    }
}
