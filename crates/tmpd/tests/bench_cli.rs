//! `tmpd bench`, `tmpd plan --planner tmpd|mpd` and `tmpd demo` on the shipped model (tiny runs).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::{SCENE, dir, fails_with, ok, s, tmpd};

/// The small lifelong run of the test below.
const LIFELONG: [&str; 8] = ["bench", "lifelong", "--planners", "topo-rrt,rrt-connect", "--trials", "2", "--seed", "3"];

#[test]
fn lifelong_bench_writes_its_contract_files_and_figures() {
    let d = dir("lifelong");
    let out = d.join("run");
    let out_arg = s(&out);
    let run = || tmpd(&[&LIFELONG[..], &["--out", &out_arg]].concat());
    ok(&run());
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    // The planners' effective settings are recorded.
    assert_eq!(results["config"]["settings"]["rrt-connect"]["max_extension"], 0.3);
    assert!(results["config"]["settings"]["topo-rrt"].is_object());
    assert_eq!(results["config"]["settings"]["topo-rrt"]["veto"], "end", "the paper's veto by default");
    // ... with the robot radius the benchmark plans and checks each at.
    for name in ["topo-rrt", "rrt-connect"] {
        assert_eq!(results["config"]["settings"][name]["robot_radius"], 0.05, "{name}");
    }
    // Both planners reach every goal of these two seeded trials; Topo-RRT, tether-aware, never
    // tangles.
    assert_eq!(results["planners"]["topo-rrt"]["tangle_free"], 1.0);
    for name in ["topo-rrt", "rrt-connect"] {
        let p = &results["planners"][name];
        assert_eq!(p["trials"], 2);
        assert_eq!(p["reach"], 1.0, "{name}");
        for key in ["mean", "std", "median"] {
            assert!(p["time_s"][key].is_number());
        }
        for metric in ["topo_energy", "path_length", "smoothness"] {
            assert!(p[metric]["mean"].is_number() && p[metric]["std"].is_number());
        }
    }
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(out.join("trials.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    // The tangle-free share is the records' own: trials whose every step kept the tether untangled.
    for name in ["topo-rrt", "rrt-connect"] {
        let mine: Vec<&serde_json::Value> = lines.iter().filter(|l| l["planner"] == name).collect();
        let untangled = mine
            .iter()
            .filter(|l| l["reach"] == true && l["steps"].as_array().unwrap().iter().all(|s| s["tangle_free"] == true))
            .count();
        assert_eq!(results["planners"][name]["tangle_free"].as_f64(), Some(untangled as f64 / mine.len() as f64));
        // ... and at every instant: every step's own along verdict.
        let along = mine
            .iter()
            .filter(|l| {
                l["reach"] == true && l["steps"].as_array().unwrap().iter().all(|s| s["tangle_free_along"] == true)
            })
            .count();
        assert_eq!(results["planners"][name]["tangle_free_along"].as_f64(), Some(along as f64 / mine.len() as f64));
        assert!(along <= untangled, "{name}: tangle-free along implies at the end");
    }
    for l in &lines {
        assert_eq!(l["waypoints"].as_array().unwrap().len(), 5);
        assert!(l["scene"]["obstacles"].is_array() && l["anchor"].is_array() && l["seed"] == 3);
        for step in l["steps"].as_array().unwrap() {
            for key in ["path", "time_s", "reached", "collision_free", "tangle_free", "max_abs_winding"] {
                assert!(!step[key].is_null(), "{key}");
            }
            // The worst instant of a step is at least its end.
            let (w, along) =
                (step["max_abs_winding"].as_f64().unwrap(), step["max_abs_winding_along"].as_f64().unwrap());
            assert!(along >= w - 1e-9, "{along} < {w}");
            assert_eq!(step["tangle_free_along"], step["tangle_free"] == true && along < 0.95);
        }
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("| Topo-RRT |") && table.contains("| Tangle-free (along) |"));
    // `--veto along` is recorded; Topo-RRT, which prunes every node, plans the same paths.
    let along_out = d.join("along");
    let along_args = ["--planners", "topo-rrt", "--trials", "1", "--veto", "along", "--no-figures", "--out"];
    ok(&tmpd(&[&LIFELONG[..2], &LIFELONG[6..], &along_args[..], &[&s(&along_out)]].concat()));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(along_out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["settings"]["topo-rrt"]["veto"], "along");
    let first: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(along_out.join("trials.jsonl")).unwrap().lines().next().unwrap())
            .unwrap();
    let same = lines.iter().find(|l| l["planner"] == "topo-rrt" && l["trial"] == 0).unwrap();
    assert_eq!(first["steps"].as_array().unwrap().len(), same["steps"].as_array().unwrap().len());
    for (a, b) in first["steps"].as_array().unwrap().iter().zip(same["steps"].as_array().unwrap()) {
        assert_eq!(a["path"], b["path"]);
    }
    assert!(out.join("planners.svg").exists());
    // Rerunning finds every trial done.
    ok(&run());
    assert_eq!(std::fs::read_to_string(out.join("trials.jsonl")).unwrap().lines().count(), 4);
    fails_with(
        &tmpd(&["bench", "lifelong", "--planners", "topo-rrt,nope", "--trials", "1", "--out", &s(&d.join("x"))]),
        "unknown planner 'nope'",
    );
}

#[test]
fn diffusion_planners_run_on_the_shipped_model() {
    let d = dir("plan");
    let scene = d.join("s.json");
    std::fs::write(&scene, SCENE).unwrap();
    for planner in ["mpd", "tmpd"] {
        let out =
            ok(&tmpd(&["plan", "--planner", planner, "--scene", &s(&scene), "--start=-0.7,-0.6", "--goal", "0.7,0.6"]));
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["planner"], planner);
        let path = v["path"].as_array().unwrap();
        assert_eq!(path.len(), 64);
        assert!(v["tangle_free"].is_boolean() && v["max_abs_winding"].is_number());
        // The stats name what a diffusion planner did, not a search planner's counters.
        let st = &v["stats"];
        assert!(
            st["batches"].as_u64().unwrap() >= 1
                && st["samples"].as_u64().unwrap() >= st["free_samples"].as_u64().unwrap()
        );
        assert!(st["iterations"].is_null() && st["nodes"].is_null());
        assert_eq!(st["classes"].is_number(), planner == "tmpd");
    }
    // `--config` sets a planner's settings by name; an unknown one is an error naming it.
    let args = ["plan", "--planner", "tmpd", "--scene", &s(&scene), "--start=-0.7,-0.6", "--goal", "0.7,0.6"];
    let out = ok(&tmpd(&[&args[..], &["--config", r#"{"sampler": {"samples": 8}}"#]].concat()));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["stats"]["samples"].as_u64().unwrap() % 8, 0, "{v}");
    fails_with(&tmpd(&[&args[..], &["--config", r#"{"sampler": {"sample": 8}}"#]].concat()), "sample");
    // The fast convolutions plan the same query (their sums differ from the default's in the last
    // bits only, so the plan is a valid one, not necessarily the same).
    let fast: serde_json::Value = serde_json::from_str(&ok(&tmpd(&[&args[..], &["--fast-kernels"]].concat()))).unwrap();
    assert_eq!(fast["path"].as_array().unwrap().len(), 64, "{fast}");
    assert!(fast["stats"]["batches"].as_u64().unwrap() >= 1);
    // A corrupt model file: a clear error naming the file.
    let bad = d.join("bad.safetensors");
    std::fs::write(&bad, b"not a model").unwrap();
    std::fs::write(d.join("bad.json"), "{}").unwrap();
    let out = tmpd(&[
        "plan",
        "--planner",
        "tmpd",
        "--scene",
        &s(&scene),
        "--start=-0.7,-0.6",
        "--goal",
        "0.7,0.6",
        "--model",
        &s(&bad),
    ]);
    fails_with(&out, "bad.safetensors");
}

#[test]
fn ablation_sweeps_a_sampler_field() {
    let d = dir("ablation");
    let out = d.join("abl");
    let text =
        ok(&tmpd(&["bench", "ablation", "--trials", "1", "--sweep", "samples=6", "--out", &s(&out), "--no-figures"]));
    assert!(text.contains("| samples | 6 | 1 |") && text.contains("| Median time (s) |"), "{text}");
    assert!(out.join("samples=6").join("results.json").exists());
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("samples=6").join("config.json")).unwrap()).unwrap();
    let set = &config["settings"]["tmpd"];
    assert_eq!(
        (&set["sampler"]["samples"], &set["sampler"]["retries"], &set["unwind"]),
        (&6.into(), &tmpd_diffusion::SamplerConfig::tmpd().retries.into(), &true.into())
    );
    fails_with(
        &tmpd(&["bench", "ablation", "--trials", "1", "--sweep", "nonsense=1", "--out", &s(&out)]),
        "no field 'nonsense'",
    );
}

#[test]
fn demo_runs_a_lifelong_trial_and_draws_it() {
    let d = dir("demo");
    let pic = d.join("demo.svg");
    let text = ok(&tmpd(&["demo", "--out", &s(&pic)]));
    assert!(text.contains("planner: TMPD") && text.contains("picture:"), "{text}");
    let svg = std::fs::read_to_string(&pic).unwrap();
    assert!(svg.contains("<svg"));
    // The picture explains itself: a legend of what is drawn, the goals numbered.
    let texts: Vec<&str> =
        svg.split("<text").skip(1).filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim())).collect();
    for label in ["executed path", "taut tether", "base-map obstacle", "added obstacle", "1", "5"] {
        assert!(texts.contains(&label), "the demo picture lacks '{label}': {texts:?}");
    }
    assert!(texts.iter().any(|t| t.starts_with("anchor")) && texts.iter().any(|t| t.contains("samples")), "{texts:?}");
}

#[test]
fn a_benchmark_gives_topo_astar_the_papers_radius_and_records_it() {
    // Regression (issue 15): the relaxed 0.02 is a benchmark setting, recorded in config.json.
    let out = dir("astar-radius").join("run");
    let args =
        ["bench", "lifelong", "--planners", "topo-astar,topo-vg", "--trials", "1", "--seed", "3", "--no-figures"];
    ok(&tmpd(&[&args[..], &["--out", &s(&out)]].concat()));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["settings"]["topo-astar"]["robot_radius"], 0.02);
    assert_eq!(config["settings"]["topo-vg"]["robot_radius"], 0.05);
    // The ground truth: Topo-VG is its own optimum; Topo-A*'s tangle-free lattice paths are never
    // shorter than the optimum at its radius (up to the drawn arcs' 3e-4).
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let ratio = |name: &str, key: &str| results["planners"][name]["length_ratio"][key].as_f64().unwrap();
    assert!((ratio("topo-vg", "mean") - 1.0).abs() < 1e-9 && (ratio("topo-vg", "p90") - 1.0).abs() < 1e-9);
    assert!(ratio("topo-astar", "median") >= 1.0 - 3e-4, "{}", ratio("topo-astar", "median"));
    assert!(std::fs::read_to_string(out.join("table.md")).unwrap().contains("| Length / optimum (median) |"));
    for line in std::fs::read_to_string(out.join("trials.jsonl")).unwrap().lines() {
        let trial: serde_json::Value = serde_json::from_str(line).unwrap();
        let want = if trial["planner"] == "topo-astar" { 0.02 } else { 0.05 };
        assert_eq!(trial["robot_radius"], want, "{}", trial["planner"]);
    }
}

#[test]
fn a_figure_never_fails_the_benchmark() {
    // Regression (issue 15): this run exited 1 after every trial ran, because TMPD planned no step
    // of trial 0 and Fig. 4 insisted on trial 0.
    let out = dir("figure-never-fails").join("run");
    let args = ["bench", "lifelong", "--planners", "tmpd,mpd", "--trials", "2", "--seed", "8675309"];
    let text = ok(&tmpd(&[&args[..], &["--out", &s(&out)]].concat()));
    for file in ["results.json", "table.md", "trials.jsonl", "config.json"] {
        assert!(out.join(file).exists(), "{file}: {text}");
    }
}

/// One planner's block of an OMPL benchmark log, read by the grammar `ompl_benchmark_statistics`
/// reads it with.
struct OmplPlanner {
    name: String,
    common: Vec<String>,
    properties: Vec<String>,
    runs: Vec<Vec<String>>,
}

fn parse_ompl(text: &str) -> (String, Vec<OmplPlanner>) {
    let mut lines = text.lines();
    let mut next = || lines.next().expect("the log ends early").to_string();
    let count = |l: &str, tail: &str| -> usize {
        assert!(l.ends_with(tail), "'{l}' should end with '{tail}'");
        l.split_whitespace().next().unwrap().parse().unwrap()
    };
    assert_eq!(next().split_whitespace().nth(1), Some("version"));
    let experiment = next();
    let name = experiment.strip_prefix("Experiment ").expect("Experiment line").to_string();
    let props = count(&next(), "experiment properties");
    for _ in 0..props {
        let l = next();
        let (lhs, _) = l.split_once(" = ").expect("name TYPE = value");
        assert_eq!(lhs.split(' ').count(), 2, "{l}");
    }
    assert!(next().starts_with("Running on "));
    assert!(next().starts_with("Starting at "));
    for _ in 0..2 {
        assert_eq!(next(), "<<<|");
        while next() != "|>>>" {}
    }
    assert!(next().ends_with("is the random seed"));
    assert!(next().ends_with("seconds per run"));
    assert!(next().ends_with("MB per run"));
    assert!(next().ends_with("seconds spent to collect the data"));
    assert_eq!(count(&next(), "enum type"), 1);
    let status = next();
    assert!(status.starts_with("status|Unknown status|") && status.split('|').count() == 11, "{status}");
    let planners = count(&next(), "planners");
    let mut out = Vec::new();
    for _ in 0..planners {
        let name = next();
        let n = count(&next(), "common properties");
        let common: Vec<String> = (0..n).map(|_| next()).collect();
        let n = count(&next(), "properties for each run");
        let properties: Vec<String> = (0..n).map(|_| next()).collect();
        let n = count(&next(), "runs");
        let runs: Vec<Vec<String>> = (0..n)
            .map(|_| {
                let l = next();
                assert!(l.ends_with("; "), "a run line ends with '; ': {l}");
                l.split("; ").map(str::to_string).take(properties.len()).collect()
            })
            .collect();
        assert_eq!(next(), ".");
        out.push(OmplPlanner { name, common, properties, runs });
    }
    (name, out)
}

#[test]
fn a_benchmark_writes_an_ompl_log_that_reads_back_step_by_step() {
    let d = dir("ompl");
    let out = d.join("run");
    let log = d.join("run.log");
    ok(&tmpd(&[&LIFELONG[..], &["--out", &s(&out), "--no-figures", "--ompl-log", &s(&log)]].concat()));
    let text = std::fs::read_to_string(&log).unwrap();
    let (name, planners) = parse_ompl(&text);
    assert_eq!(name, "tmpd-run");
    let records: Vec<serde_json::Value> = std::fs::read_to_string(out.join("trials.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(planners.len(), 2);
    for p in &planners {
        let planner = p.name.strip_prefix("tmpd_").unwrap();
        assert!(p.common.iter().all(|c| c.contains(" = ") && c.split(" = ").next().unwrap().split(' ').count() == 2));
        for want in [
            "time REAL",
            "solved BOOLEAN",
            "status ENUM",
            "solution length REAL",
            "tangle_free BOOLEAN",
            "trial INTEGER",
            "step INTEGER",
        ] {
            assert!(p.properties.iter().any(|x| x == want), "{planner}: no '{want}'");
        }
        let col = |name: &str| p.properties.iter().position(|x| x.starts_with(name)).unwrap();
        // One run per planning step, in trial order, with the step's own figures. (`trials.jsonl`
        // is in the order the trials finished: classical trials run side by side.)
        let mut mine: Vec<&serde_json::Value> = records.iter().filter(|r| r["planner"] == planner).collect();
        mine.sort_by_key(|r| r["trial"].as_u64());
        let steps: Vec<(&serde_json::Value, usize, &serde_json::Value)> = mine
            .into_iter()
            .flat_map(|r| r["steps"].as_array().unwrap().iter().enumerate().map(move |(k, st)| (r, k, st)))
            .collect();
        assert_eq!(p.runs.len(), steps.len(), "{planner}");
        for (run, (rec, k, st)) in p.runs.iter().zip(steps) {
            assert_eq!(run.len(), p.properties.len());
            assert_eq!(run[col("trial ")], rec["trial"].to_string());
            assert_eq!(run[col("step ")], k.to_string());
            assert_eq!(run[col("time ")].parse::<f64>().unwrap(), st["time_s"].as_f64().unwrap());
            let solved = st["reached"] == true && st["collision_free"] == true;
            assert_eq!(run[col("solved ")], if solved { "1" } else { "0" });
            assert_eq!(run[col("status ")], if solved { "6" } else { run[col("status ")].as_str() });
            assert_eq!(run[col("tangle_free ")], if st["tangle_free"] == true { "1" } else { "0" });
        }
    }
    // The same log from the finished run, but for its date line.
    let again = d.join("again.log");
    ok(&tmpd(&["bench", "export-ompl", &s(&out), &s(&again)]));
    let strip = |t: &str| t.lines().filter(|l| !l.starts_with("Starting at")).collect::<Vec<_>>().join("\n");
    assert_eq!(strip(&std::fs::read_to_string(&again).unwrap()), strip(&text));
    fails_with(&tmpd(&["bench", "export-ompl", &s(&d.join("nothing")), &s(&again)]), "cannot read run config");
    // OMPL's own script, where Debian's ompl-demos installs it (bench/peers/ompl_planner_arena.sh).
    let script = std::path::Path::new("/usr/bin/ompl_benchmark_statistics");
    if !script.exists() {
        eprintln!("skipping the check with OMPL's own script: {} is not installed", script.display());
        return;
    }
    let db = d.join("results.db");
    let status = std::process::Command::new("python3").arg(script).arg(&log).arg("-d").arg(&db).status().unwrap();
    assert!(status.success());
    let count = std::process::Command::new("python3")
        .args(["-c", "import sqlite3,sys; c=sqlite3.connect(sys.argv[1]); print(c.execute('select count(*), count(tangle_free), count(trial) from runs').fetchone())"])
        .arg(&db)
        .output()
        .unwrap();
    let total: usize = planners.iter().map(|p| p.runs.len()).sum();
    assert_eq!(String::from_utf8_lossy(&count.stdout).trim(), format!("({total}, {total}, {total})"));
}

#[test]
fn shards_run_from_the_command_line_and_merge() {
    let d = dir("shards");
    let (a, b, m) = (d.join("a"), d.join("b"), d.join("m"));
    let base = ["bench", "lifelong", "--planners", "rrt-connect", "--trials", "3", "--seed", "5", "--no-figures"];
    ok(&tmpd(&[&base[..], &["--shard", "0/2", "--out", &s(&a)]].concat()));
    ok(&tmpd(&[&base[..], &["--shard", "1/2", "--out", &s(&b)]].concat()));
    ok(&tmpd(&["bench", "merge", &s(&m), &s(&b), &s(&a), "--no-figures"]));
    let trials: Vec<u64> = std::fs::read_to_string(m.join("trials.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["trial"].as_u64().unwrap())
        .collect();
    assert_eq!(trials, [0, 1, 2]);
    fails_with(&tmpd(&[&base[..], &["--shard", "2/2", "--out", &s(&a)]].concat()), "expected a shard I/N");
    fails_with(&tmpd(&["bench", "merge", &s(&m), &s(&a)]), "shard 1/2 is missing");
}

#[test]
fn the_results_page_is_one_file_with_every_step_inlined() {
    let d = dir("view");
    let out = d.join("run");
    ok(&tmpd(&[&LIFELONG[..], &["--out", &s(&out), "--no-figures"]].concat()));
    ok(&tmpd(&["bench", "view", &s(&out)]));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    // Self-contained: no external script, style, image or request.
    let without_svg_namespace = html.replace("http://www.w3.org/2000/svg", "");
    for needle in ["<script src", "<link", "<img", "http://", "https://", "fetch("] {
        assert!(!without_svg_namespace.contains(needle), "the page loads something: {needle}");
    }
    let start = html.find("const DATA = ").unwrap() + "const DATA = ".len();
    let end = start + html[start..].find(";\nconst $").unwrap();
    let data: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
    let records: Vec<serde_json::Value> = std::fs::read_to_string(out.join("trials.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let runs = data["runs"].as_array().unwrap();
    assert_eq!(runs.len(), records.len());
    for rec in &records {
        let run = runs.iter().find(|r| r["trial"] == rec["trial"] && r["planner"] == rec["planner"]).unwrap();
        let steps = run["steps"].as_array().unwrap();
        assert_eq!(steps.len(), rec["steps"].as_array().unwrap().len());
        for (s, want) in steps.iter().zip(rec["steps"].as_array().unwrap()) {
            assert_eq!(s["tangle_free"], want["tangle_free"]);
            let n_obstacles = data["scenes"][rec["trial"].to_string()]["obstacles"].as_array().unwrap().len();
            assert_eq!(s["w"].as_array().unwrap().len(), n_obstacles, "|W| per obstacle");
            assert!(s["taut"].as_array().unwrap().len() >= 4, "a taut tether after every step");
        }
    }
    fails_with(&tmpd(&["bench", "view", &s(&d.join("none"))]), "cannot read results file");
}

#[test]
fn the_paper_protocol_rows_draw_one_paper_batch_and_every_step_records_what_it_drew() {
    let d = dir("paper-rows");
    let out = d.join("run");
    let few = r#"tmpd={"sampler":{"denoise_steps":4,"final_evaluations":1}}"#;
    let args = ["bench", "single", "--planners", "mpd-paper,tmpd", "--trials", "2", "--seed", "4", "--no-figures"];
    ok(&tmpd(&[&args[..], &["--config", few, "--out", &s(&out)]].concat()));
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let results: serde_json::Value = serde_json::from_str(&read("results.json")).unwrap();
    let settings = &results["config"]["settings"];
    assert_eq!(settings["tmpd"]["sampler"]["denoise_steps"], 4, "--config reaches the planner");
    assert_eq!(settings["tmpd"]["sampler"]["samples"], 70, "the rest stays at the defaults");
    assert_eq!(settings["mpd-paper"]["sampler"]["retries"], 0);
    assert_eq!(settings["mpd-paper"]["sampler"]["repair_steps"], 0);
    assert_eq!(results["config"]["lifelong"]["scenes"], 1, "Table I's own scenes");
    let mut steps = 0;
    for line in read("trials.jsonl").lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        for step in r["steps"].as_array().unwrap() {
            let Some(stats) = step.get("stats").filter(|s| s.is_object()) else { continue };
            let batches = stats["batches"].as_u64().unwrap();
            let per_batch = if r["planner"] == "mpd-paper" { 25 + 5 } else { 4 + 1 };
            assert_eq!(stats["evaluations"].as_u64(), Some(per_batch * batches), "{stats}");
            if r["planner"] == "mpd-paper" {
                assert_eq!((batches, stats["retries"].as_u64()), (1, Some(0)), "one batch, no retries");
            }
            assert!(stats["samples"].as_u64().unwrap() >= stats["free_samples"].as_u64().unwrap());
            steps += 1;
        }
    }
    assert!(steps >= 3, "{steps} steps recorded their stats");
    let sampling = &results["planners"]["mpd-paper"]["sampling"];
    assert_eq!(sampling["evaluations_mean"], 30.0);
    assert_eq!(sampling["retried"], 0.0);
    assert_eq!(sampling["trials_without_retry"], 1.0);
    assert!(read("table.md").contains("MPD (paper protocol)"));
    assert!(results["config"].get("fast_kernels").is_none(), "the default records no kernels");
    // `--fast-kernels` is recorded in the run's config, and a default run cannot resume it.
    let fast = d.join("fast");
    ok(&tmpd(&[&args[..], &["--config", few, "--out", &s(&fast), "--fast-kernels"]].concat()));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fast.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["fast_kernels"], true);
    assert!(!tmpd(&[&args[..], &["--config", few, "--out", &s(&fast)]].concat()).status.success());
    // Bad settings fail before any trial, naming the planner.
    let bad = |config: &str, needle: &str| {
        fails_with(&tmpd(&[&args[..], &["--config", config, "--out", &s(&d.join("bad"))]].concat()), needle);
    };
    bad(r#"tmpd={"sampler":{"denoise_stepz":4}}"#, "denoise_stepz");
    bad(r#"topo-vg={}"#, "no planner 'topo-vg'");
    bad("tmpd=[1]", "JSON object");
    bad("tmpd", "PLANNER=JSON");
    assert!(!d.join("bad").join("trials.jsonl").exists());
}
