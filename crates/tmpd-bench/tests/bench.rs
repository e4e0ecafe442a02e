//! Metrics, resume and determinism of the benchmark runner (with the fast tether-blind RRT).
#![allow(clippy::unwrap_used, missing_docs)]

use tmpd_bench::lifelong::{StepRecord, TrialRecord};
use tmpd_bench::report::summarize;
use tmpd_bench::{LifelongConfig, PlannerKind, RunSpec, run};
use tmpd_geom::{Vec2, resample_polyline};

fn step(path: Vec<[f64; 2]>, time_s: f64, reached: bool, tangle_free: bool) -> StepRecord {
    StepRecord {
        path,
        time_s,
        reached,
        collision_free: true,
        tangle_free,
        max_abs_winding: 0.1,
        tangle_free_along: tangle_free,
        max_abs_winding_along: Some(0.1),
        optimal_length: None,
        tether_length: 1.0,
        max_tether_length_along: Some(1.0),
        within_tether_length: None,
        stats: None,
        error: None,
    }
}

fn record(trial: usize, steps: Vec<StepRecord>, reach: bool, tangle_free: bool, topo_energy: f64) -> TrialRecord {
    TrialRecord {
        trial,
        planner: PlannerKind::Tmpd,
        seed: 0,
        scene: serde_json::Value::Null,
        anchor: [0.0, 0.0],
        waypoints: vec![],
        robot_radius: 0.05,
        steps,
        reach,
        tangle_free,
        tangle_free_along: tangle_free,
        topo_energy,
        within_tether_length: None,
    }
}

#[test]
fn records_written_before_the_along_fields_still_load() {
    let rec = record(0, vec![step(vec![[0.0, 0.0], [1.0, 0.0]], 1.0, true, true)], true, true, 2.0);
    let mut v = serde_json::to_value(&rec).unwrap();
    v.as_object_mut().unwrap().remove("tangle_free_along");
    for s in v["steps"].as_array_mut().unwrap() {
        let s = s.as_object_mut().unwrap();
        assert!(s.remove("tangle_free_along").is_some() && s.remove("max_abs_winding_along").is_some());
    }
    let old: TrialRecord = serde_json::from_str(&v.to_string()).unwrap();
    assert!(old.tangle_free && !old.tangle_free_along, "not known to be tangle-free along: counted as not");
    assert_eq!((old.steps[0].tangle_free_along, old.steps[0].max_abs_winding_along), (false, None));
    assert_eq!(old.steps[0].path, rec.steps[0].path);
}

#[test]
fn metrics_follow_their_definitions() {
    let straight = vec![[0.0, 0.0], [1.0, 0.0]];
    let corner = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
    let a = record(0, vec![step(straight.clone(), 1.0, true, true), step(corner, 3.0, true, true)], true, true, 2.0);
    let b = record(1, vec![step(straight, 2.0, true, false)], true, false, 4.0);
    let c = record(2, vec![step(vec![], 10.0, false, true)], false, false, 0.0);
    let m = summarize(&[&a, &b, &c], &LifelongConfig::default());
    assert_eq!(m.trials, 3);
    assert!((m.reach - 2.0 / 3.0).abs() < 1e-12);
    assert!((m.tangle_free - 1.0 / 3.0).abs() < 1e-12);
    assert!((m.tangle_free_along - 1.0 / 3.0).abs() < 1e-12);
    // A trial that tangled only in the middle of a step counts at the end, not along.
    let mid = TrialRecord { tangle_free_along: false, ..a.clone() };
    let m_mid = summarize(&[&mid, &b, &c], &LifelongConfig::default());
    assert_eq!((m_mid.tangle_free, m_mid.tangle_free_along), (m.tangle_free, 0.0));
    assert!((m.time_s.mean - 4.0).abs() < 1e-12 && (m.time_s.median - 2.5).abs() < 1e-12, "{:?}", m.time_s);
    assert!((m.topo_energy.mean - 3.0).abs() < 1e-12 && (m.topo_energy.std - 1.0).abs() < 1e-12);
    // Steps of reached trials only: lengths 1, 2, 1.
    assert!((m.path_length.mean - 4.0 / 3.0).abs() < 1e-12);
    // Straight steps are perfectly smooth. The corner, resampled to 64 points 2/63 apart, has its
    // vertex between points 31 and 32: the second differences there are both (-1, 1)/63, and
    // every other one is zero, so its smoothness is 2·√2/63 / dt² = 126·√2 (dt = 1/63).
    let corner = 126.0 * 2f64.sqrt();
    assert!((m.smoothness.mean - corner / 3.0).abs() < 1e-9, "{:?}", m.smoothness);
    assert!((m.smoothness.std - 84.0).abs() < 1e-9, "population std of (0, 126·√2, 0): {:?}", m.smoothness);
    let r = resample_polyline(&[Vec2::new(0.0, 0.0), Vec2::new(3.0, 0.0)], 4);
    assert!(r.iter().enumerate().all(|(i, p)| (p.x - i as f64).abs() < 1e-12 && p.y == 0.0));
}

fn spec(trials: usize) -> RunSpec {
    let mut cfg = LifelongConfig::default();
    cfg.trial.waypoints = 2;
    RunSpec {
        cfg,
        seed: 7,
        trials,
        planners: vec![PlannerKind::RrtConnect, PlannerKind::TopoRrt],
        model: None,
        sampler: None,
        settings: Vec::new(),
        jobs: Some(2),
        veto: tmpd_topo::VetoMode::End,
        vetoes: Default::default(),
        candidates: tmpd_diffusion::Candidates::Diffusion,
        shard: None,
    }
}

fn without_times(mut v: Vec<TrialRecord>) -> Vec<TrialRecord> {
    for r in &mut v {
        for s in &mut r.steps {
            s.time_s = 0.0;
            if let Some(st) = &mut s.stats {
                st.time_s = 0.0;
            }
        }
    }
    v
}

#[test]
fn an_interrupted_run_resumes_to_the_same_results() {
    let dir = std::env::temp_dir().join(format!("tmpd-bench-resume-{}", std::process::id()));
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    let _ = std::fs::remove_dir_all(&dir);
    let reference = without_times(run(&spec(3), &full, &|_, _| {}).unwrap());
    assert_eq!(reference.len(), 6);
    assert!(full.join("results.json").exists() && full.join("table.md").exists());
    // Interrupt: keep two finished trials and half of a third line.
    run(&spec(3), &cut, &|_, _| {}).unwrap();
    let text = std::fs::read_to_string(cut.join("trials.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let partial = format!("{}\n{}\n{}", lines[0], lines[1], &lines[2][..lines[2].len() / 2]);
    std::fs::write(cut.join("trials.jsonl"), partial).unwrap();
    std::fs::remove_file(cut.join("results.json")).unwrap();
    let first = std::sync::Mutex::new(None);
    let resumed = without_times(
        run(&spec(3), &cut, &|done, _| {
            first.lock().unwrap().get_or_insert(done);
        })
        .unwrap(),
    );
    assert_eq!(*first.lock().unwrap(), Some(2), "two trials were kept");
    assert_eq!(resumed, reference, "same records whatever the interruption and the thread count");
    assert_eq!(std::fs::read_to_string(cut.join("trials.jsonl")).unwrap().lines().count(), 6);
    // Another configuration in the same folder is refused.
    assert!(run(&spec(4), &cut, &|_, _| {}).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `results.json` without its timings.
fn results_without_times(dir: &std::path::Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("time_s");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    strip(&mut v);
    v
}

#[test]
fn shards_merge_to_the_unsharded_run() {
    use tmpd_bench::{Shard, merge};
    let dir = std::env::temp_dir().join(format!("tmpd-bench-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let full = without_times(run(&spec(5), &dir.join("full"), &|_, _| {}).unwrap());
    let shard = |i: usize| RunSpec { shard: Some(Shard { index: i, count: 3 }), ..spec(5) };
    let dirs: Vec<_> = (0..3).map(|i| dir.join(format!("shard{i}"))).collect();
    for (i, d) in dirs.iter().enumerate() {
        let recs = run(&shard(i), d, &|_, _| {}).unwrap();
        assert!(recs.iter().all(|r| r.trial % 3 == i), "shard {i} runs its own trials only");
    }
    // In any order of the folders: the same records and every non-timing figure.
    let merged =
        without_times(merge(&dir.join("merged"), &[dirs[2].clone(), dirs[0].clone(), dirs[1].clone()]).unwrap());
    assert_eq!(merged, full);
    assert_eq!(results_without_times(&dir.join("merged")), results_without_times(&dir.join("full")));
    let lines = std::fs::read_to_string(dir.join("merged/trials.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), full.len());
    // A missing shard, a shard given twice, a shard of another run, an unsharded run: refused.
    let refused = |dirs: &[std::path::PathBuf], needle: &str| {
        let e = merge(&dir.join("bad"), dirs).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    };
    refused(&dirs[..2], "shard 2/3 is missing");
    refused(&[dirs[0].clone(), dirs[1].clone(), dirs[1].clone()], "are both shard 1/3");
    let other = dir.join("other");
    run(&RunSpec { seed: 8, ..shard(2) }, &other, &|_, _| {}).unwrap();
    refused(&[dirs[0].clone(), dirs[1].clone(), other], "another configuration");
    refused(&[dir.join("full")], "is not a shard");
    // An unfinished shard (a trial cut from its journal) is named.
    let cut = dir.join("cut");
    run(&shard(0), &cut, &|_, _| {}).unwrap();
    let text = std::fs::read_to_string(cut.join("trials.jsonl")).unwrap();
    std::fs::write(cut.join("trials.jsonl"), text.lines().skip(1).map(|l| format!("{l}\n")).collect::<String>())
        .unwrap();
    refused(&[cut, dirs[1].clone(), dirs[2].clone()], "is in no shard");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_sampling_summary_counts_what_the_steps_drew() {
    use tmpd_plan::PlanStats;
    let drew = |batches: usize, retraced: usize, samples: usize, free: usize| PlanStats {
        batches: Some(batches),
        retries: Some(batches - 1),
        retraced: Some(retraced),
        samples: Some(samples),
        free_samples: Some(free),
        evaluations: Some(6 * batches),
        ..PlanStats::default()
    };
    let path = vec![[0.0, 0.0], [1.0, 0.0]];
    let mut s1 = step(path.clone(), 1.0, true, true);
    s1.stats = Some(drew(1, 0, 70, 20));
    let mut s2 = step(path.clone(), 2.0, true, true);
    s2.stats = Some(drew(3, 1, 210, 4));
    let mut s3 = step(path.clone(), 2.0, true, true);
    s3.stats = Some(drew(9, 8, 630, 0));
    let mut classical = step(path, 0.1, true, true);
    classical.stats = Some(PlanStats::search(0.1, 10, 5));
    let a = record(0, vec![s1, s2, s3, classical], true, true, 1.0);
    let m = summarize(&[&a], &LifelongConfig::default()).sampling.unwrap();
    assert_eq!(m.steps, 3, "steps that count batches only");
    assert!((m.retried - 2.0 / 3.0).abs() < 1e-12 && (m.retraced - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!((m.batches_median, m.batches_p90, m.batches_max), (3.0, 9.0, 9));
    assert!((m.samples_mean - 910.0 / 3.0).abs() < 1e-9 && (m.free_samples_mean - 8.0).abs() < 1e-12);
    assert_eq!(m.evaluations_mean, Some(6.0 * 13.0 / 3.0));
    assert_eq!(m.trials_without_retry, 0.0, "its one trial retried");
    let mut once = step(vec![[0.0, 0.0], [1.0, 0.0]], 1.0, true, true);
    once.stats = Some(drew(1, 0, 70, 20));
    let c = record(2, vec![once], true, true, 1.0);
    assert_eq!(summarize(&[&a, &c], &LifelongConfig::default()).sampling.unwrap().trials_without_retry, 0.5);
    // A planner that draws no batches has no sampling summary.
    let b = record(1, vec![step(vec![[0.0, 0.0], [1.0, 0.0]], 0.1, true, true)], true, true, 1.0);
    assert!(summarize(&[&b], &LifelongConfig::default()).sampling.is_none());
}

#[test]
fn the_capstan_summary_is_e_to_the_mu_theta_of_the_final_tether() {
    // From the anchor (−0.6, 0) over a circle of radius 0.2 to (0.6, 0): the final taut tether
    // wraps the circle between its two tangent points, θ = π − 2·acos(0.2 / 0.6).
    let scene = tmpd_geom::Scene::new(
        tmpd_geom::Bounds::square(1.0),
        vec![tmpd_geom::Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)],
    );
    let over = vec![[-0.6, 0.0], [-0.3, 0.35], [0.3, 0.35], [0.6, 0.0]];
    let mut wrapped = record(0, vec![step(over, 1.0, true, true)], true, true, 0.0);
    wrapped.scene = scene.to_json_value();
    wrapped.anchor = [-0.6, 0.0];
    let mut straight = record(1, vec![step(vec![[-0.6, -0.5], [0.6, -0.5]], 1.0, true, true)], true, true, 0.0);
    straight.scene = wrapped.scene.clone();
    straight.anchor = [-0.6, -0.5];
    let unreached = record(2, vec![step(vec![], 1.0, false, true)], false, false, 0.0);
    let c = summarize(&[&wrapped, &straight, &unreached], &LifelongConfig::default()).capstan.unwrap();
    let theta = std::f64::consts::PI - 2.0 * (0.2f64 / 0.6).acos();
    let expected = (0.3 * theta).exp();
    // Over the two reached trials: 1 (no contact) and e^{μθ}.
    assert!((c.ratio.mean - 0.5 * (1.0 + expected)).abs() < 1e-3, "{c:?} vs {expected}");
    assert!((c.ratio.p90 - expected).abs() < 1e-3, "{c:?}");
    assert!((c.under - 2.0 / 3.0).abs() < 1e-12, "both reached trials are under K = 5, of three");
    // At μ = 1 and K = 1.5 (`tmpd bench --mu 1 --max-tension-ratio 1.5`) the wrapped one is over.
    let cfg = LifelongConfig { capstan: tmpd_topo::CapstanVeto { mu: 1.0, max_ratio: 1.5 }, ..Default::default() };
    let c = summarize(&[&wrapped, &straight, &unreached], &cfg).capstan.unwrap();
    assert!((c.ratio.p90 - theta.exp()).abs() < 1e-3 && theta.exp() > 1.5, "{c:?}");
    assert!((c.mu, c.max_ratio) == (1.0, 1.5) && (c.under - 1.0 / 3.0).abs() < 1e-12, "{c:?}");
}

#[test]
fn spearman_is_the_rank_correlation() {
    use tmpd_bench::tether::spearman;
    let a = [1.0, 2.0, 3.0, 4.0];
    assert!((spearman(&a, &[10.0, 20.0, 25.0, 100.0]).unwrap() - 1.0).abs() < 1e-12, "monotone");
    assert!((spearman(&a, &[4.0, 3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12, "reversed");
    // Ties get their mean rank: ranks (1, 2.5, 2.5, 4) against (1, 2, 3, 4).
    let r = spearman(&a, &[1.0, 2.0, 2.0, 3.0]).unwrap();
    assert!((r - 4.5 / (5.0f64 * 4.5).sqrt()).abs() < 1e-12, "{r}");
    assert!(spearman(&a, &[1.0; 4]).is_none() && spearman(&a[..1], &a[..1]).is_none());
}
