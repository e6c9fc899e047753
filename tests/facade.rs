//! Integration tests of the facade: the `saltation simulate` contract, bad
//! input, clean stops, the bed cache, reproducibility and the couplings.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Parser;
use saltation::bed::settled_bed;
use saltation::cli::{Cli, CliError};
use saltation::{RunOptions, Schedule, Simulation, TurbulenceMode, run_scene};
use saltation_tests::{bed_cache, out_dir, tiny_scene};

fn simulate(args: &[&str]) -> (Result<(), CliError>, String) {
    let mut argv = vec!["simulate"];
    argv.extend_from_slice(args);
    saltation(&argv)
}

/// `saltation ARGS` (a subcommand and its flags), run in this process.
fn saltation(args: &[&str]) -> (Result<(), CliError>, String) {
    let mut argv = vec!["saltation"];
    argv.extend_from_slice(args);
    let cli = Cli::try_parse_from(argv).expect("flags parse");
    let mut out = Vec::new();
    let r = cli.run(&mut out);
    (r, String::from_utf8(out).unwrap())
}

fn tiny_config_file(name: &str) -> String {
    let dir = out_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.json");
    std::fs::write(&path, serde_json::to_string(&tiny_scene()).unwrap()).unwrap();
    path.display().to_string()
}

/// The tiny scene under a strong wind with a low feed, short camera frames
/// and snapshots: a 30 ms run has hops, crossings, splashes and files of
/// every kind.
fn active_tiny_config_file(name: &str) -> String {
    let mut scene = tiny_scene();
    scene.shields_ratio = Schedule::constant(3.0);
    scene.dissipation = 0.05;
    scene.feed_rate = Schedule::constant(0.05);
    scene.feed_height_d = 2.5;
    scene.camera_window_d = [1.0, 60.0];
    scene.camera_frame = 0.002;
    scene.snapshot_interval = 0.01;
    let dir = out_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.json");
    std::fs::write(&path, serde_json::to_string(&scene).unwrap()).unwrap();
    path.display().to_string()
}

/// Every file under `dir` but the metadata (wall times) and the checkpoint,
/// by path relative to `dir`, with its bytes.
fn run_files(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut files = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().display().to_string();
            if p.is_dir() {
                stack.push(p);
            } else if !["metadata.json", "checkpoint.bin", "scene.json"].contains(&rel.as_str()) {
                files.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    files
}

#[test]
fn a_run_resumed_from_its_checkpoint_writes_the_bytes_of_a_straight_run() {
    let cfg = active_tiny_config_file("resume_config");
    let cache = bed_cache().display().to_string();
    let (straight, split) = (out_dir("resume_straight"), out_dir("resume_split"));
    let (a, b) = (straight.display().to_string(), split.display().to_string());
    let common = [
        "--config",
        cfg.as_str(),
        "--seed",
        "3",
        "--bed-cache",
        cache.as_str(),
    ];
    let run = |args: &[&str]| {
        let (r, out) = simulate(args);
        r.unwrap();
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    let mut argv = common.to_vec();
    argv.extend(["--duration", "0.03", "--out", &a, "--json", "--no-progress"]);
    let whole = run(&argv);
    // The same run stopped at 12 ms with checkpoints every 5 ms, then
    // resumed from its folder to 30 ms.
    let mut argv = common.to_vec();
    argv.extend([
        "--duration",
        "0.012",
        "--checkpoint-every",
        "0.005",
        "--out",
        &b,
    ]);
    argv.extend(["--json", "--no-progress"]);
    let first = run(&argv);
    assert_eq!(first["resumed_from"], serde_json::Value::Null);
    assert_eq!(first["continuation"], serde_json::Value::Null);
    let at_12_ms = out_dir("resume_branch").join("at_12_ms.bin");
    std::fs::create_dir_all(at_12_ms.parent().unwrap()).unwrap();
    std::fs::copy(split.join("checkpoint.bin"), &at_12_ms).unwrap();
    let resumed = run(&[
        "--resume",
        &b,
        "--duration",
        "0.03",
        "--json",
        "--no-progress",
    ]);
    approx::assert_relative_eq!(
        resumed["resumed_from"].as_f64().unwrap(),
        0.012,
        epsilon = 1e-12
    );
    for key in [
        "duration",
        "mean_flux",
        "airborne_mean",
        "bursts",
        "particle_steps",
        "steps",
    ] {
        assert_eq!(resumed[key], whole[key], "{key}");
    }
    assert!(
        whole["impacts"].as_u64().unwrap() > 0,
        "the run had no impact"
    );
    let (fa, fb) = (run_files(&straight), run_files(&split));
    assert!(fa.contains_key("hops.csv") && fa.contains_key("snapshots/particles_00002.vtk"));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs");
    }
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(split.join("metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["resumed_from"]["steps"], 12_000);
    // The legs: 0–12 ms from the bed, 12–30 ms from the checkpoint.
    let legs = resumed["legs"].as_array().unwrap();
    assert_eq!(legs.len(), 2);
    assert_eq!(
        [&legs[0]["resumed"], &legs[1]["resumed"]],
        [&serde_json::json!(false), &serde_json::json!(true)]
    );
    assert_eq!(first["legs"][0]["to"], legs[0]["to"]);
    assert_eq!(legs[0]["to"], legs[1]["from"]);
    assert_eq!(legs[1]["to"], resumed["duration"]);
    assert_eq!(legs[1]["same_bits"], true);
    let total: f64 = legs.iter().map(|l| l["wall_s"].as_f64().unwrap()).sum();
    approx::assert_relative_eq!(
        resumed["wall_s_total"].as_f64().unwrap(),
        total,
        max_relative = 1e-12
    );
    assert_eq!(meta["summary"]["legs"].as_array().unwrap().len(), 2);
    // `saltation checkpoint` on the resumed run's folder: where it ended.
    let (r, shown) = saltation(&["checkpoint", &b, "--json"]);
    r.unwrap();
    let shown: serde_json::Value = serde_json::from_str(&shown).unwrap();
    assert_eq!(shown["steps"], resumed["steps"]);
    assert_eq!(shown["legs"], resumed["legs"]);
    assert_eq!(shown["format"], saltation::sim::STATE_VERSION);
    assert_eq!(shown["continuation"]["same_bits"], true);
    let (r, text) = saltation(&["checkpoint", &b]);
    r.unwrap();
    assert!(text.contains("the writer's bits"), "{text}");
    let (r, unchecked) = saltation(&["checkpoint", &b, "--no-check", "--json"]);
    r.unwrap();
    let unchecked: serde_json::Value = serde_json::from_str(&unchecked).unwrap();
    assert!(unchecked["continuation"].is_null());
    assert_eq!(unchecked["bursts"], shown["bursts"]);
    // The continuation probe: this build is the writer.
    assert_eq!(meta["resumed_from"]["same_bits"], true);
    assert_eq!(resumed["continuation"]["same_bits"], true);
    assert!(resumed["continuation"]["probe_steps"].as_u64().unwrap() > 0);
    assert_eq!(meta["files"]["checkpoint"], "checkpoint.bin");
    // Branches from the 12 ms checkpoint: with the saved θ/θc given again,
    // the straight run's bytes; with the wind stopped, the same record up
    // to 12 ms (the header and 13 samples) and less flux after it.
    let from = at_12_ms.display().to_string();
    let (same, calm) = (out_dir("resume_branch_same"), out_dir("resume_branch_calm"));
    let (c, d) = (same.display().to_string(), calm.display().to_string());
    let branch = |dir: &str, ratio: &str| {
        let argv = [
            "--resume",
            from.as_str(),
            "--shields-ratio",
            ratio,
            "--duration",
            "0.03",
        ];
        run(&[&argv[..], &["--out", dir, "--json", "--no-progress"]].concat())
    };
    branch(&c, "3");
    // (its folder lacks the snapshot the first leg wrote at 10 ms, in its own)
    let mut before_branch = fa.clone();
    before_branch.remove("snapshots/particles_00000.vtk");
    assert!(
        run_files(&same) == before_branch,
        "a branch with the saved θ/θc is the straight run"
    );
    let calmed = branch(&d, "0");
    assert!(calmed["mean_flux"].as_f64().unwrap() < whole["mean_flux"].as_f64().unwrap());
    let series = |dir: &std::path::Path| std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let (a_rows, d_rows) = (series(&straight), series(&calm));
    let ratio_at = |rows: &str, k: usize| {
        rows.lines()
            .nth(k)
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .to_owned()
    };
    assert_eq!(
        ratio_at(&d_rows, 13),
        "3",
        "before the branch: the saved schedule"
    );
    assert_eq!(ratio_at(&d_rows, 14), "0", "after it: the new one");
    assert_eq!(
        d_rows.lines().take(14).collect::<Vec<_>>(),
        a_rows.lines().take(14).collect::<Vec<_>>()
    );
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(calm.join("metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["resumed_from"]["changed_shields_ratio"], true);
    assert_eq!(meta["resumed_from"]["changed_feed_rate"], false);
    // A branch to another ⟨ε⟩: the same record up to 12 ms, then the
    // tracers of the new model (redrawn) drive another one.
    let gusty = out_dir("resume_branch_gusty");
    let g = gusty.display().to_string();
    let argv = [
        "--resume",
        &from,
        "--dissipation",
        "0.2",
        "--duration",
        "0.03",
    ];
    let gust = run(&[&argv[..], &["--out", &g, "--json", "--no-progress"]].concat());
    assert_eq!(gust["dissipation"], 0.2);
    assert_eq!(gust["legs"][1]["branch"], true);
    let g_rows = series(&gusty);
    assert_eq!(
        g_rows.lines().take(14).collect::<Vec<_>>(),
        a_rows.lines().take(14).collect::<Vec<_>>()
    );
    assert_ne!(g_rows, a_rows, "another ⟨ε⟩ changed nothing");
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(gusty.join("metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["resumed_from"]["changed_dissipation"], true);
    assert_eq!(meta["resumed_from"]["changed_lagrangian_time"], false);
    assert_eq!(meta["scene"]["dissipation"], 0.2);
    // The end checkpoint is at 30 ms: resuming it to 30 ms steps nothing and
    // writes the same files again; resuming it to 20 ms is refused.
    let (r, text) = simulate(&["--resume", &b, "--duration", "0.03", "--no-progress"]);
    r.unwrap();
    assert!(
        run_files(&split) == fa,
        "the saved state's outputs, written again"
    );
    // The text report says where the run came from, and that its wall time is the leg's.
    assert!(
        text.contains("resumed from     t = 0.030 s") && text.contains("of this leg"),
        "{text}"
    );
    let (r, _) = simulate(&["--resume", &b, "--duration", "0.02", "--no-progress"]);
    let e = r.unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("t = 0.03"), "{e}");
}

#[test]
fn a_run_stopped_at_once_leaves_a_checkpoint_that_resumes_to_the_straight_run() {
    let scene = tiny_scene();
    saltation_tests::ensure_cached_bed(&scene, 3).unwrap();
    let (stopped, straight) = (out_dir("resume_stopped"), out_dir("resume_stopped_ref"));
    let options = |dir: &std::path::Path, stop: bool| RunOptions {
        duration: 0.005,
        seed: 3,
        out_dir: Some(dir.to_owned()),
        bed_cache: Some(bed_cache()),
        stop: Some(Arc::new(AtomicBool::new(stop))),
        checkpoint_every: Some(1.0),
        ..RunOptions::new(0.005)
    };
    let first = run_scene(&scene, &options(&stopped, true)).unwrap();
    assert!(first.summary.stopped_early && first.summary.steps == 0);
    let checkpoint = stopped.join(saltation::run::CHECKPOINT_FILE);
    assert!(checkpoint.exists(), "a stopped run leaves its checkpoint");
    let resumed = saltation::run::resume_run(&checkpoint, &options(&stopped, false)).unwrap();
    let whole = run_scene(&scene, &options(&straight, false)).unwrap();
    assert_eq!(resumed.summary.resumed_from, Some(0.0));
    assert_eq!(resumed.summary.steps, whole.summary.steps);
    assert_eq!(run_files(&stopped), run_files(&straight));
}

#[test]
fn resume_refuses_scene_flags_and_bad_checkpoints_clearly() {
    for flag in [
        ["--seed", "4"],
        ["--turbulence", "off"],
        ["--config", "{}"],
        ["--snapshot-interval", "1"],
    ] {
        let argv = ["saltation", "simulate", "--resume", "x", flag[0], flag[1]];
        assert!(
            Cli::try_parse_from(argv).is_err(),
            "{flag:?} accepted with --resume"
        );
    }
    let (r, _) = simulate(&["--duration", "1", "--checkpoint-every", "0.1"]);
    let e = r.unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(
        e.to_string().contains("--checkpoint-every needs --out"),
        "{e}"
    );
    let dir = out_dir("resume_bad");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("none.bin").display().to_string();
    let (r, _) = simulate(&["--resume", &missing, "--duration", "1", "--no-progress"]);
    let e = r.unwrap_err();
    assert!(e.to_string().contains("none.bin"), "{e}");
    let junk = dir.join("junk.bin");
    std::fs::write(&junk, b"not a checkpoint at all").unwrap();
    let junk = junk.display().to_string();
    let (r, _) = simulate(&["--resume", &junk, "--duration", "1", "--no-progress"]);
    let e = r.unwrap_err();
    assert!(e.to_string().contains("bad magic"), "{e}");
    let (r, _) = saltation(&["checkpoint", &junk]);
    let e = r.unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("bad magic"), "{e}");
    let (r, _) = saltation(&["checkpoint", &missing]);
    assert!(r.unwrap_err().to_string().contains("none.bin"));
}

#[test]
fn negative_duration_is_a_clear_input_error_with_exit_code_2() {
    let (r, _) = simulate(&["--duration", "-1"]);
    let e = r.unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("--duration"), "{e}");
}

#[test]
fn nan_shields_ratio_is_rejected() {
    let (r, _) = simulate(&["--shields-ratio", "NaN"]);
    let e = r.unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("--shields-ratio"), "{e}");
}

#[test]
fn unknown_flag_is_rejected_by_the_parser() {
    assert!(Cli::try_parse_from(["saltation", "simulate", "--no-such-flag"]).is_err());
}

#[test]
fn unwritable_output_folder_fails_with_its_path() {
    let (r, _) = simulate(&[
        "--duration",
        "0.001",
        "--out",
        "/proc/saltation-cannot-write-here",
    ]);
    let e = r.unwrap_err();
    assert_ne!(e.exit_code(), 0);
    assert!(
        e.to_string().contains("/proc/saltation-cannot-write-here"),
        "{e}"
    );
}

#[test]
fn simulate_json_has_the_contract_keys() {
    let cfg = tiny_config_file("json_contract");
    let cache = bed_cache().display().to_string();
    let (r, text) = simulate(&[
        "--config",
        &cfg,
        "--duration",
        "0.002",
        "--seed",
        "3",
        "--bed-cache",
        &cache,
        "--json",
    ]);
    r.unwrap();
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    for key in [
        "duration",
        "mean_flux",
        "airborne_mean",
        "bursts",
        "mean_waiting_time",
        "wall_s",
        "particle_steps",
        "threads",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {text}");
    }
    assert!((v["duration"].as_f64().unwrap() - 0.002).abs() < 1e-9);
    assert!(v["particle_steps"].as_u64().unwrap() > 0);
    assert!(v["threads"].as_u64().unwrap() >= 1);
    // The quiet time split at the first burst: the same keys as `saltation bursts`.
    let onsets: u64 = ["first_onset", "between_bursts"]
        .iter()
        .map(|k| {
            for sub in ["quiet_time", "onsets", "quiet_time_per_onset"] {
                assert!(v[k].get(sub).is_some(), "missing {k}.{sub} in {text}");
            }
            v[k]["onsets"].as_u64().unwrap()
        })
        .sum();
    assert_eq!(Some(onsets), v["burst_onsets"].as_u64());
    // The trend test: a 2 ms record has no onset after a first burst, and
    // the key says so (as `saltation bursts` does).
    assert!(v["onset_trend"]["error"].is_string(), "{text}");
    // Nor does it hold a wait, completed or censored.
    assert!(v["waiting_survival"]["error"].is_string(), "{text}");
}

#[test]
fn a_stopped_run_still_writes_every_output() {
    let scene = tiny_scene();
    // The bed first: a stop during its preparation is another case (the
    // bed is not cached, nothing is written). Run alone, this test used to
    // find no cached bed and fail there.
    saltation_tests::ensure_cached_bed(&scene, 3).unwrap();
    let dir = out_dir("stopped");
    let options = RunOptions {
        duration: 10.0,
        seed: 3,
        out_dir: Some(dir.clone()),
        bed_cache: Some(bed_cache()),
        stop: Some(Arc::new(AtomicBool::new(true))),
        ..RunOptions::new(10.0)
    };
    let report = run_scene(&scene, &options).unwrap();
    assert!(report.summary.stopped_early);
    for f in [
        "metadata.json",
        "series.csv",
        "camera.csv",
        "bursts.csv",
        "profiles.csv",
        "hops.csv",
        "splash.csv",
        "flux.svg",
        "burst_sizes.svg",
        "waiting_times.svg",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metadata.json")).unwrap()).unwrap();
    // every default of the scene is recorded, T_L0 included
    assert!(
        (meta["scene"]["lagrangian_time"].as_f64().unwrap() - scene.lagrangian_time).abs() < 1e-15
    );
    assert!((meta["scene"]["box_d"][1].as_f64().unwrap() - 60.0).abs() < 1e-12);
    assert!(meta["summary"]["stopped_early"].as_bool().unwrap());
    // the time resolution of the least resolved contact is recorded beside the reference one
    let e = &meta["engine"];
    let (tc, tc_min) = (
        e["contact_time_over_dt"].as_f64().unwrap(),
        e["smallest_pair_contact_time_over_dt"].as_f64().unwrap(),
    );
    assert!(
        tc >= 8.0 && tc_min > 0.0 && tc_min <= tc,
        "tc/dt {tc}, smallest pair {tc_min}"
    );
    assert!((meta["scene"]["wake_speed"].as_f64().unwrap() - scene.wake_speed).abs() < 1e-15);
}

#[test]
fn the_settled_bed_is_cached_per_seed() {
    let scene = tiny_scene();
    let (a, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let (b, from_cache) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    assert!(from_cache);
    assert_eq!(a, b);
    assert!(a.settled, "the tiny bed settles within the time cap");
}

#[test]
fn runs_are_bit_identical_for_a_seed_and_for_any_thread_count() {
    let scene = tiny_scene();
    let (bed, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut sim = Simulation::new(scene.clone(), &bed, 11).unwrap();
                for _ in 0..3000 {
                    sim.step().unwrap();
                }
                sim.dem().particles().position().to_vec()
            })
    };
    let one = run(1);
    assert_eq!(one, run(1));
    assert_eq!(one, run(2));
}

#[test]
fn without_turbulence_the_tracers_play_no_part() {
    // turbulence_sde.md §6.3: with u_s off the simulator is the deterministic case.
    let mut scene = tiny_scene();
    scene.turbulence_mode = TurbulenceMode::Off;
    let (bed, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let run = |seed: u64| {
        let mut sim = Simulation::new(scene.clone(), &bed, seed).unwrap();
        assert!(sim.tracers().is_none());
        for _ in 0..2000 {
            sim.step().unwrap();
        }
        sim.dem().particles().velocity().to_vec()
    };
    // the tracer seed changes nothing
    assert_eq!(run(1), run(2));
}

#[test]
fn a_shields_schedule_changes_the_imposed_stress() {
    let mut scene = tiny_scene();
    scene.shields_ratio = Schedule::constant(1.0).step(0.001, 0.5).unwrap();
    let (bed, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let mut sim = Simulation::new(scene.clone(), &bed, 1).unwrap();
    let tau0 = sim.wind().shear_stress();
    for _ in 0..1500 {
        sim.step().unwrap();
    }
    let tau1 = sim.wind().shear_stress();
    assert!((tau1 / tau0 - 0.5).abs() < 1e-12, "τ ∝ θ: {tau0} → {tau1}");
    assert!((sim.shields_ratio() - 0.5).abs() < 1e-15);
}

#[test]
fn feeding_launches_grains_into_the_air() {
    let mut scene = tiny_scene();
    scene.shields_ratio = Schedule::constant(0.0);
    scene.turbulence_mode = TurbulenceMode::Off;
    scene.feed_rate = Schedule::constant(0.01);
    let (bed, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let mut sim = Simulation::new(scene.clone(), &bed, 1).unwrap();
    let mut max_air = 0;
    for k in 0..20_000 {
        sim.step().unwrap();
        if k % 100 == 0 {
            let h = sim.bed_height() + 2.0 * scene.diameter;
            let air = saltation::observe::airborne_count(sim.dem().particles().position(), h);
            max_air = max_air.max(air);
        }
    }
    let launched = sim.forcing().feed.launched();
    // 0.01 kg/(m s) × Lz / m ≈ 0.9 grains per ms
    assert!(launched >= 10, "{launched} grains launched");
    assert!(max_air >= 1, "no fed grain got above h0 + 2D");
}

#[test]
fn a_misspelt_or_retired_config_key_or_a_bad_schedule_is_an_input_error_not_ignored() {
    let dir = out_dir("config_typo");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text, says) in [
        (
            "typo.json",
            r#"{"shields_ratoi": 2.0}"#,
            "unknown field `shields_ratoi`",
        ),
        (
            "nested.json",
            r#"{"deep_sleep": {"sped": 1e-3}}"#,
            "unknown field `sped`",
        ),
        (
            "retired.json",
            r#"{"fixed_depth_d": 4.0}"#,
            "frozen_depth_d",
        ),
        // a schedule is checked as `Schedule::from_knots` checks it (an empty one panicked)
        (
            "no_knots.json",
            r#"{"feed_rate": {"knots": []}}"#,
            "at least one knot",
        ),
        (
            "unsorted.json",
            r#"{"shields_ratio": {"knots": [[1.0, 1.1], [0.5, 1.0]]}}"#,
            "comes before",
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let p = path.display().to_string();
        let (r, out) = simulate(&["--config", p.as_str(), "--duration", "0.001"]);
        let e = r.unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
        let msg = e.to_string();
        assert!(msg.contains(says) && msg.contains(name), "{msg}");
        assert!(out.is_empty());
    }
    // The metadata of older runs records the retired field as null: it parses.
    let path = dir.join("old_metadata_scene.json");
    std::fs::write(&path, r#"{"fixed_depth_d": null, "dissipation": 0.03}"#).unwrap();
    let p = path.display().to_string();
    match Cli::try_parse_from(["saltation", "simulate", "--config", p.as_str()])
        .unwrap()
        .command
    {
        saltation::cli::Command::Simulate(a) => {
            assert!((a.scene().unwrap().dissipation - 0.03).abs() < 1e-15);
        }
        _ => unreachable!("parsed a simulate command"),
    }
}

#[test]
fn config_file_values_hold_unless_a_flag_overrides_them() {
    let dir = out_dir("config_override");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.json");
    std::fs::write(&path, r#"{"dissipation": 0.05, "lagrangian_time": 0.7}"#).unwrap();
    let p = path.display().to_string();
    let scene = |extra: &[&str]| {
        let mut argv = vec!["saltation", "simulate", "--config", p.as_str()];
        argv.extend_from_slice(extra);
        match Cli::try_parse_from(argv).unwrap().command {
            saltation::cli::Command::Simulate(a) => a.scene().unwrap(),
            _ => unreachable!("parsed a simulate command"),
        }
    };
    let s = scene(&[]);
    assert!((s.dissipation - 0.05).abs() < 1e-15);
    assert!((s.lagrangian_time - 0.7).abs() < 1e-15);
    // fields missing from the file keep the paper's defaults
    assert!((s.shields_ratio.value(0.0) - 1.02).abs() < 1e-15);
    let s = scene(&["--dissipation", "0.01", "--shields-ratio", "0.9"]);
    assert!((s.dissipation - 0.01).abs() < 1e-15);
    assert!((s.shields_ratio.value(0.0) - 0.9).abs() < 1e-15);
}

#[test]
fn config_written_inline_is_read_as_the_file_would_be() {
    let scene =
        |config: &str| match Cli::try_parse_from(["saltation", "simulate", "--config", config])
            .unwrap()
            .command
        {
            saltation::cli::Command::Simulate(a) => a.scene(),
            _ => unreachable!("parsed a simulate command"),
        };
    let s = scene(r#" {"rolling_resistance": {"friction": 0.5}, "dissipation": 0.05}"#).unwrap();
    assert!((s.dissipation - 0.05).abs() < 1e-15);
    let rr = s.rolling_resistance.expect("rolling resistance on");
    assert!((rr.friction - 0.5).abs() < 1e-15);
    // a typo inline is the same input error as in a file, naming the field
    let e = scene(r#"{"disipation": 0.05}"#).unwrap_err();
    assert_eq!(e.exit_code(), 2, "{e}");
    assert!(e.to_string().contains("disipation"), "{e}");
    // a name that is not inline JSON is still a file, and a missing one says so
    let e = scene("no-such-scene.json").unwrap_err();
    assert!(e.to_string().contains("no-such-scene.json"), "{e}");
}

#[test]
fn a_run_records_the_splash_statistics_and_both_bed_heights() {
    // A tiny bed under a strong wind, so that grains hop and splash.
    let mut scene = tiny_scene();
    scene.shields_ratio = Schedule::constant(12.0);
    scene.dissipation = 0.05;
    let dir = out_dir("splash_and_bed_heights");
    let mut options = RunOptions::new(0.06);
    options.seed = 3;
    options.out_dir = Some(dir.clone());
    options.bed_cache = Some(bed_cache());
    let report = run_scene(&scene, &options).unwrap();
    let s = &report.summary;
    let obs = report.simulation.observers();
    // splash: one row per impact, every hop's end is an impact
    assert!(s.impacts > 0, "no impacts: the test exercised nothing");
    assert_eq!(s.impacts, obs.hops.hops.len());
    assert_eq!(s.impacts, obs.splash.impacts.len());
    let csv = std::fs::read_to_string(dir.join("splash.csv")).unwrap();
    assert_eq!(csv.lines().count(), s.impacts + 1);
    assert!(csv.starts_with("time,particle,x,z,impact_speed,impact_angle,ejecta,"));
    assert!(
        s.ejecta_per_impact
            .is_some_and(|e| e.is_finite() && e >= 0.0)
    );
    // both h0 at every profile update (every 100 steps), the lineage one
    // appended as the last series column
    assert_eq!(obs.bed_rules.updates, report.simulation.steps() / 100);
    assert_eq!(report.series.lineage_bed_height[0], None);
    assert!(
        report.series.lineage_bed_height[1..]
            .iter()
            .all(|h| h.is_some())
    );
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    assert_eq!(
        series.lines().next(),
        Some("time,shields_ratio,flux,q_star,airborne,bed_height,lineage_bed_height")
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metadata.json")).unwrap()).unwrap();
    assert!(meta["bed_height_rules"]["mean_difference_d"].is_number());
    assert_eq!(meta["summary"]["impacts"].as_u64(), Some(s.impacts as u64));
    assert!((meta["splash"]["window_s"].as_f64().unwrap() - 0.01).abs() < 1e-15);
    let json = saltation::cli::simulate::summary_json(s);
    for key in [
        "impacts",
        "ejecta_per_impact",
        "rebound_ratio",
        "rebound_ratio_median",
        "lineage_bed_height_difference_d",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
}

#[test]
fn splash_flags_are_checked() {
    for (flag, value) in [
        ("--splash-window", "0"),
        ("--splash-window", "NaN"),
        ("--splash-radius", "-1"),
        ("--splash-radius", "inf"),
    ] {
        let (r, _) = simulate(&[flag, value, "--duration", "0.001"]);
        let e = r.unwrap_err();
        assert_eq!(e.exit_code(), 2, "{flag} {value}: {e}");
        assert!(e.to_string().contains(flag), "{e}");
    }
}
#[test]
fn on_a_settled_bed_under_wind_the_lineage_and_solid_fraction_bed_heights_agree_within_half_a_diameter()
 {
    // saltation_physics.md §6.3: "they should agree within ≈ 0.5 D". They do
    // on this bed, where the exposed grains above h0 carry the whole imposed
    // stress (τg(0) ≥ τ). Where they carry less, the air stress below h0
    // stays positive (grains below h0 feel no wind, D6) and the lineage
    // rule falls to the floor instead: docs/validation.md gives both cases.
    let mut scene = tiny_scene();
    scene.dissipation = 0.01; // θ/θc = 1.02: the bed stays put
    let (bed, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let mut sim = Simulation::new(scene.clone(), &bed, 3).unwrap();
    for _ in 0..5_000 {
        sim.step().unwrap();
    }
    let c = sim.observers().bed_rules;
    let d = scene.diameter;
    assert_eq!(c.updates, 50);
    let diff = c.mean_difference().unwrap() / d;
    assert!(diff.abs() < 0.5, "lineage − solid-fraction h0 = {diff} D");
    assert_eq!(c.fraction_within_half_d(), Some(1.0));
    let w = sim.wind();
    assert!(w.grain_stress()[0] >= w.shear_stress());
}

/// Bit patterns of the state a run carries on (positions, velocities,
/// spins, statuses, tangential springs by pair).
fn engine_fingerprint(dem: &saltation::dem::Simulation) -> Vec<u64> {
    let p = dem.particles();
    let mut f: Vec<u64> = Vec::new();
    for v in p
        .position()
        .iter()
        .chain(p.velocity())
        .chain(p.angular_velocity())
    {
        f.extend(v.to_array().map(f64::to_bits));
    }
    f.extend(p.status().iter().map(|s| *s as u64));
    for ([i, j], h) in dem.pairs().iter().zip(dem.contact_histories()) {
        if *h != glam::DVec3::ZERO {
            f.push(u64::from(*i) << 32 | u64::from(*j));
            f.extend(h.to_array().map(f64::to_bits));
        }
    }
    f
}

#[test]
fn a_run_from_the_cached_bed_equals_the_run_from_the_bed_prepared_in_memory() {
    let mut scene = tiny_scene();
    scene.shields_ratio = Schedule::constant(12.0);
    scene.dissipation = 0.05;
    let dir = out_dir("bed_state_cache");
    let (in_memory, from_cache) = settled_bed(&scene, 11, &dir).unwrap();
    assert!(!from_cache, "a fresh cache folder prepares the bed");
    let (cached, from_cache) = settled_bed(&scene, 11, &dir).unwrap();
    assert!(from_cache);
    assert!(in_memory.state.is_some());
    assert_eq!(cached, in_memory);
    let mut a = Simulation::new(scene.clone(), &in_memory, 11).unwrap();
    let mut b = Simulation::new(scene, &cached, 11).unwrap();
    // the run starts with the settled bed's tangential springs loaded
    let loaded = a
        .dem()
        .contact_histories()
        .iter()
        .filter(|h| h.length() > 0.0)
        .count();
    assert!(loaded > 50, "{loaded} loaded tangential springs");
    assert_eq!(a.time().to_bits(), 0f64.to_bits());
    for k in 0..3_000 {
        a.step().unwrap();
        b.step().unwrap();
        if k % 500 == 499 {
            assert_eq!(engine_fingerprint(a.dem()), engine_fingerprint(b.dem()));
        }
    }
    assert!(a.awake_count() > 0);
    let (sa, sb) = (&a.observers().series, &b.observers().series);
    assert_eq!(
        sa.flux.iter().map(|q| q.to_bits()).collect::<Vec<_>>(),
        sb.flux.iter().map(|q| q.to_bits()).collect::<Vec<_>>()
    );
}

#[test]
fn the_restored_engine_continues_the_settled_engine_bit_for_bit() {
    use saltation::bed::{prepare_engine, restore_engine};
    use saltation::dem::{Gravity, LinearSpringDashpot, SimConfig};
    let scene = tiny_scene();
    let prepared = prepare_engine(&scene, 12).unwrap();
    let mut settled = prepared.simulation;
    let mut state = Vec::new();
    settled.save_checkpoint(&mut state).unwrap();
    let law = || {
        LinearSpringDashpot::new(scene.stiffness, scene.restitution, scene.friction)
            .unwrap()
            .with_tangential_stiffness(scene.stiffness_ratio * scene.stiffness)
            .unwrap()
    };
    // the run's engine: the scene's box height, skin and sleeping thresholds
    let config = SimConfig {
        dt: Some(scene.dt),
        sleep: scene.sleep_config(),
        skin: Some(scene.skin_d * scene.diameter),
        ..SimConfig::default()
    };
    let n = settled.particles().len();
    let mut run = restore_engine(&scene, &state, n, law(), config).unwrap();
    assert_eq!((run.time().to_bits(), run.step_count()), (0, 0));
    assert!(run.sim_box().ly() > settled.sim_box().ly());
    assert!(
        run.skin() > settled.skin(),
        "the run's skin rebuilds the pair list"
    );
    let mut g1 = Gravity::new(glam::DVec3::new(0.0, -scene.gravity, 0.0));
    let mut g2 = g1;
    let rebuilds = run.rebuild_count();
    settled.step(&mut [&mut g1]);
    run.step(&mut [&mut g2]);
    assert_eq!(
        run.rebuild_count(),
        rebuilds + 1,
        "the new skin rebuilds the pair list"
    );
    assert!(run.pairs().len() > settled.pairs().len());
    for _ in 1..20_000 {
        settled.step(&mut [&mut g1]);
        run.step(&mut [&mut g2]);
    }
    // the larger skin adds pairs with no spring; the loaded springs and all
    // the motion are the same bits
    assert_eq!(engine_fingerprint(&settled), engine_fingerprint(&run));
    assert!(
        settled.contact_histories().iter().any(|h| h.length() > 0.0),
        "no spring was loaded: the test exercised nothing"
    );
    // a bed state that does not fit the scene is refused, not misread
    let mut other = scene.clone();
    other.box_d[0] *= 2.0;
    assert!(restore_engine(&other, &state, n, law(), config).is_err());
    assert!(restore_engine(&scene, &state, n + 1, law(), config).is_err());
    assert!(restore_engine(&scene, &state[..60], n, law(), config).is_err());
}

#[test]
fn progress_and_no_progress_are_refused_together() {
    let r = Cli::try_parse_from(["saltation", "simulate", "--progress", "--no-progress"]);
    assert!(r.is_err());
    assert!(Cli::try_parse_from(["saltation", "simulate", "--no-progress"]).is_ok());
}
