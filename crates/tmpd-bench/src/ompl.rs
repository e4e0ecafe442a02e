//! OMPL's benchmark log format (what `ompl::tools::Benchmark::saveResultsToStream` writes and
//! `ompl_benchmark_statistics` loads into the SQLite database that Planner Arena opens): one
//! experiment, each planner with its settings as common properties, one run per planning step.
//!
//! The grammar, as the script reads it: a version line, `Experiment NAME`, optional experiment
//! properties (`name TYPE = value`), `Running on HOST`, `Starting at DATE`, the setup and the CPU
//! between `<<<|` and `|>>>`, the seed, the time and memory limit per run, the total time, the
//! `status` enum, then per planner its name, its common properties, its run property names
//! (`name TYPE`, spaces allowed: they become `_` in the database), the runs (`v; v; ...; `, empty
//! for a missing value) and a closing `.`.

use crate::lifelong::{TrialRecord, replay_steps};
use serde_json::Value;
use std::fmt::Write;
use tmpd_geom::{Scene, polyline_length, resample_polyline, smoothness};
use tmpd_topo::Barrier;

/// OMPL's `PlannerStatus` names, in its enum order (the `status` column holds the index).
pub const STATUS: [&str; 10] = [
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
    "Infeasible",
];

/// The run properties of every step, OMPL's standard ones first, then ours (with their types).
pub const RUN_PROPERTIES: [&str; 16] = [
    "time REAL",
    "solved BOOLEAN",
    "status ENUM",
    "solution length REAL",
    "solution smoothness REAL",
    "solution clearance REAL",
    "solution segments INTEGER",
    "tangle_free BOOLEAN",
    "tangle_free_along BOOLEAN",
    "max_abs_winding REAL",
    "max_abs_winding_along REAL",
    "topo_energy REAL",
    "tether_length REAL",
    "optimal_length REAL",
    "trial INTEGER",
    "step INTEGER",
];

/// The status of a step: exact for a reached, collision-free step; approximate for a path that
/// misses or collides; else from the planner's error (timeout, infeasible where a search ran out
/// of states, abort otherwise).
fn status(s: &crate::StepRecord) -> usize {
    if !s.path.is_empty() {
        return if s.reached && s.collision_free { 6 } else { 5 };
    }
    let e = s.error.as_deref().unwrap_or("");
    if e.contains("stop condition") {
        4
    } else if e.starts_with("the start") {
        1
    } else if e.starts_with("the goal") {
        2
    } else if e.contains("search exhausted") {
        9
    } else {
        8
    }
}

fn num(x: f64) -> String {
    if x.is_finite() { format!("{x}") } else { String::new() }
}

fn flag(b: bool) -> &'static str {
    if b { "1" } else { "0" }
}

/// A planner's settings flattened to `path TYPE = value` lines (nested objects joined by `.`).
fn settings_lines(prefix: &str, v: &Value, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                settings_lines(&p, x, out);
            }
        }
        Value::Bool(b) => out.push(format!("{prefix} BOOLEAN = {}", flag(*b))),
        Value::Number(n) if n.is_i64() || n.is_u64() => out.push(format!("{prefix} INTEGER = {n}")),
        Value::Number(n) => out.push(format!("{prefix} REAL = {n}")),
        Value::Null => {}
        other => out.push(format!("{prefix} TEXT = {}", other.to_string().trim_matches('"'))),
    }
}

/// Where and when: the host name, the CPU, and a UTC date for `secs` since the epoch.
pub struct Provenance {
    /// `Running on ...` (no spaces).
    pub host: String,
    /// The CPU description.
    pub cpu: String,
    /// Seconds since the Unix epoch of the start.
    pub started: u64,
}

impl Provenance {
    /// This machine, now.
    pub fn here() -> Self {
        let host = std::fs::read_to_string("/etc/hostname").map(|h| h.trim().to_string()).unwrap_or_default();
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|c| c.lines().find(|l| l.starts_with("model name")).map(|l| l.to_string()))
            .unwrap_or_default();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let started = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        let host = if host.is_empty() { "unknown".into() } else { host.replace(char::is_whitespace, "_") };
        Self { host, cpu: format!("{cpu}\ncores: {cores}"), started }
    }
}

/// `YYYY-MM-DD HH:MM:SS` (UTC) of `secs` since the epoch (civil from days, proleptic Gregorian).
fn utc(secs: u64) -> String {
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}", rem / 3600, rem / 60 % 60, rem % 60)
}

/// The OMPL benchmark log of a run: `config` is its `config.json`, `records` its trials.
pub fn log(name: &str, config: &Value, records: &[TrialRecord], at: &Provenance) -> crate::error::Result<String> {
    let mut s = String::new();
    let lifelong = &config["lifelong"];
    let get = |v: &Value, k: &str| v.get(k).and_then(Value::as_f64).unwrap_or(0.0);
    let smooth_points = lifelong.get("smoothness_points").and_then(Value::as_u64).unwrap_or(64) as usize;
    let planners: Vec<&str> =
        config["planners"].as_array().map(|a| a.iter().filter_map(Value::as_str).collect()).unwrap_or_default();
    let barrier: Barrier = serde_json::from_value(lifelong["barrier"].clone()).unwrap_or_default();
    // Trial order, whatever order the run finished them in: the same log from the same records.
    let mut records: Vec<&TrialRecord> = records.iter().collect();
    records.sort_by_key(|r| (r.planner.name(), r.trial));
    let total: f64 = records.iter().flat_map(|r| r.steps.iter().map(|s| s.time_s)).sum();
    let _ = writeln!(s, "tmpd version {}", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, "Experiment {}", name.replace(char::is_whitespace, "_"));
    let mut props = vec![
        format!("trials INTEGER = {}", config["trials"]),
        format!("waypoints INTEGER = {}", lifelong["trial"]["waypoints"]),
        format!("threshold REAL = {}", get(lifelong, "threshold")),
        format!("map TEXT = {}", lifelong["map"].as_str().unwrap_or("")),
    ];
    if let Some(l) = lifelong.get("tether_length").and_then(Value::as_f64) {
        props.push(format!("tether_length REAL = {l}"));
    }
    let _ = writeln!(s, "{} experiment properties", props.len());
    for p in &props {
        let _ = writeln!(s, "{p}");
    }
    let _ = writeln!(s, "Running on {}", at.host);
    let _ = writeln!(s, "Starting at {}", utc(at.started));
    let _ = writeln!(s, "<<<|\ntmpd bench: lifelong tethered navigation, one run per planning step\n|>>>");
    let _ = writeln!(s, "<<<|\n{}\n|>>>", at.cpu);
    let _ = writeln!(s, "{} is the random seed", config["seed"]);
    let _ = writeln!(s, "{} seconds per run", get(lifelong, "step_timeout_s"));
    let _ = writeln!(s, "0 MB per run");
    let _ = writeln!(s, "{total} seconds spent to collect the data");
    let _ = writeln!(s, "1 enum type");
    let _ = writeln!(s, "status|{}", STATUS.join("|"));
    let _ = writeln!(s, "{} planners", planners.len());
    for name in planners {
        let _ = writeln!(s, "tmpd_{name}");
        let mut common = Vec::new();
        settings_lines("", &config["settings"][name], &mut common);
        common.sort();
        let _ = writeln!(s, "{} common properties", common.len());
        for c in &common {
            let _ = writeln!(s, "{c}");
        }
        let _ = writeln!(s, "{} properties for each run", RUN_PROPERTIES.len());
        for p in RUN_PROPERTIES {
            let _ = writeln!(s, "{p}");
        }
        let mine: Vec<&TrialRecord> = records.iter().copied().filter(|r| r.planner.name() == name).collect();
        let runs: usize = mine.iter().map(|r| r.steps.len()).sum();
        let _ = writeln!(s, "{runs} runs");
        for r in mine {
            let scene = Scene::from_json_value(&r.scene)?;
            // J_topo after each step, from the tether replayed step by step.
            replay_steps(&scene, r, &mut |k, step, path, tether, ok| {
                let planned = path.len() > 1;
                let clearance =
                    path.windows(2).map(|w| scene.segment_sdf(w[0], w[1], 0.0).0).fold(f64::INFINITY, f64::min);
                let row = [
                    num(step.time_s),
                    flag(step.reached && step.collision_free).into(),
                    status(step).to_string(),
                    if planned { num(polyline_length(path)) } else { String::new() },
                    if planned { num(smoothness(&resample_polyline(path, smooth_points))) } else { String::new() },
                    if planned { num(clearance) } else { String::new() },
                    if planned { (path.len() - 1).to_string() } else { String::new() },
                    flag(step.tangle_free).into(),
                    flag(step.tangle_free_along).into(),
                    num(step.max_abs_winding),
                    step.max_abs_winding_along.map(num).unwrap_or_default(),
                    if ok { num(barrier.energy(tether.winding())) } else { String::new() },
                    num(step.tether_length),
                    step.optimal_length.map(num).unwrap_or_default(),
                    r.trial.to_string(),
                    k.to_string(),
                ];
                for v in row {
                    let _ = write!(s, "{v}; ");
                }
                s.push('\n');
                Ok(())
            })?;
        }
        s.push_str(".\n");
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::utc;

    #[test]
    fn dates_are_utc_civil_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00");
        assert_eq!(utc(1_797_460_000), "2026-12-16 22:26:40");
    }
}
