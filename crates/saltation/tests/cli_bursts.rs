//! `saltation bursts` end to end, through the binary.

use std::process::Output;

mod common;

fn run(args: &[&str], stdin: &str) -> Output {
    common::run_saltation("bursts", args, stdin)
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8(out.stdout.clone()).unwrap();
    assert_eq!(s.trim().lines().count(), 1, "exactly one JSON line: {s}");
    serde_json::from_str(&s).unwrap()
}

fn lines(xs: &[f64]) -> String {
    xs.iter().map(|x| format!("{x}\n")).collect()
}

/// Writes two records as one-value-per-line files in a fresh folder named
/// after `tag`: (the folder, the first file, the second file).
fn two_records(tag: &str, a: &[f64], b: &[f64]) -> (std::path::PathBuf, String, String) {
    let dir = std::env::temp_dir().join(format!("saltation-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (pa, pb) = (dir.join("a.csv"), dir.join("b.csv"));
    std::fs::write(&pa, lines(a)).unwrap();
    std::fs::write(&pb, lines(b)).unwrap();
    let name = |p: std::path::PathBuf| p.to_str().unwrap().to_owned();
    (dir, name(pa), name(pb))
}

#[test]
fn stdin_values_with_level_threshold_give_bursts_and_quiet_times_in_json() {
    let x = [0.0, 2.0, 3.0, 0.0, 0.0, 5.0, 0.0];
    let v = json(&run(
        &["--threshold", "1", "--dt", "0.5", "--json", "-"],
        &lines(&x),
    ));
    let obj = v.as_object().unwrap();
    let mut keys: Vec<_> = obj.keys().cloned().collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "between_bursts",
            "bursts",
            "censored_waiting_times",
            "first_onset",
            "onset_trend",
            "onsets",
            "quiet_time",
            "quiet_time_per_onset",
            "waiting_survival",
            "waiting_times"
        ]
    );
    let b = v["bursts"].as_array().unwrap();
    assert_eq!(b.len(), 2);
    assert_eq!(b[0]["start"], 0.5);
    assert_eq!(b[0]["end"], 1.5);
    assert_eq!(b[0]["duration"], 1.0);
    assert_eq!(b[0]["size"], 2.5);
    assert_eq!(b[0]["peak"], 3.0);
    assert_eq!(b[0]["censored"], false);
    assert_eq!(v["waiting_times"], serde_json::json!([1.0]));
    // The 0.5 s after the last burst is a wait still running at the end: a
    // censored wait. Kaplan–Meier: at 1 s both are at risk, one ends.
    assert_eq!(v["censored_waiting_times"], serde_json::json!([0.5]));
    let km = &v["waiting_survival"];
    assert_eq!(
        (km["completed"].as_u64(), km["censored"].as_u64()),
        (Some(1), Some(1))
    );
    assert_eq!(km["time"], serde_json::json!([1.0]));
    assert_eq!(km["at_risk"], serde_json::json!([1]));
    // quiet: 0.5 s before, 1.0 s between, 0.5 s after the bursts
    assert_eq!(v["quiet_time"], 2.0);
    assert_eq!(v["onsets"], 2);
    assert_eq!(v["quiet_time_per_onset"], 1.0);
    // Split: 0.5 s before the first burst (an onset: a quiet sample comes
    // first), then 1.5 s and one onset after it.
    assert_eq!(v["first_onset"]["quiet_time"], 0.5);
    assert_eq!(v["first_onset"]["onsets"], 1);
    assert_eq!(v["between_bursts"]["quiet_time"], 1.5);
    assert_eq!(v["between_bursts"]["onsets"], 1);
    assert_eq!(v["between_bursts"]["quiet_time_per_onset"], 1.5);
}

#[test]
fn from_rest_makes_a_burst_at_the_first_sample_an_onset() {
    let x = [4.0, 0.0, 0.0, 0.0];
    let censored = json(&run(
        &["--threshold", "1", "--dt", "1", "--json", "-"],
        &lines(&x),
    ));
    assert_eq!(censored["bursts"][0]["censored"], true);
    assert_eq!(censored["onsets"], 0);
    assert_eq!(censored["quiet_time_per_onset"], serde_json::Value::Null);
    let rest = json(&run(
        &[
            "--threshold",
            "1",
            "--dt",
            "1",
            "--from-rest",
            "--json",
            "-",
        ],
        &lines(&x),
    ));
    assert_eq!(rest["bursts"][0]["censored"], false);
    assert_eq!(rest["onsets"], 1);
    assert_eq!(rest["quiet_time_per_onset"], 3.0);
}

#[test]
fn paper_preset_at_30_fps_merges_exactly_3s_of_quiet_and_reads_a_csv_file() {
    // Spike, 90 quiet frames (3 s), spike: one burst; with 91: two.
    let mk = |quiet: usize| {
        let mut s = String::from("frame_count\n");
        s += &"0\n".repeat(100);
        s += "500\n";
        s += &"0\n".repeat(quiet);
        s += "500\n";
        s += &"0\n".repeat(100);
        s
    };
    let dir = std::env::temp_dir();
    for (quiet, n) in [(90, 1), (91, 2)] {
        let path = dir.join(format!(
            "saltation-cli-bursts-{}-{quiet}.csv",
            std::process::id()
        ));
        std::fs::write(&path, mk(quiet)).unwrap();
        let v = json(&run(
            &[
                "--preset",
                "carneiro2015",
                "--dt",
                "1/30",
                "--json",
                path.to_str().unwrap(),
            ],
            "",
        ));
        std::fs::remove_file(&path).unwrap();
        assert_eq!(v["bursts"].as_array().unwrap().len(), n, "quiet {quiet}");
        let size = v["bursts"][0]["size"].as_f64().unwrap();
        let want = if n == 1 { 1000.0 / 30.0 } else { 500.0 / 30.0 };
        assert!((size - want).abs() < 1e-9);
    }
}

#[test]
fn time_column_csv_with_increment_rule_and_gap() {
    let csv = "t,count\n0.0,0\n0.1,0\n0.2,100\n0.3,100\n0.5,0\n0.6,0\n1.0,0\n1.1,0\n";
    let v = json(&run(
        &[
            "--time-column",
            "--increment",
            "30",
            "--gap",
            "0.1",
            "--json",
            "-",
        ],
        csv,
    ));
    let b = v["bursts"].as_array().unwrap();
    assert_eq!(b.len(), 1);
    assert!((b[0]["start"].as_f64().unwrap() - 0.2).abs() < 1e-12);
    assert!((b[0]["end"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert!((b[0]["size"].as_f64().unwrap() - (100.0 * 0.1 + 100.0 * 0.2)).abs() < 1e-9);
}

#[test]
fn hysteresis_flag_keeps_one_burst_where_the_level_flickers() {
    let x = [0.0, 5.0, 2.0, 4.5, 2.0, 4.5, 0.0, 0.0];
    let h = json(&run(
        &["--threshold", "4", "--hysteresis", "1", "--json", "-"],
        &lines(&x),
    ));
    assert_eq!(h["bursts"].as_array().unwrap().len(), 1);
    let l = json(&run(&["--threshold", "4", "--json", "-"], &lines(&x)));
    assert_eq!(l["bursts"].as_array().unwrap().len(), 3);
}

#[test]
fn human_summary_reports_counts_and_the_burst_table() {
    let out = run(
        &["--threshold", "1", "-"],
        &lines(&[0.0, 2.0, 0.0, 3.0, 0.0]),
    );
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("bursts: 2 (0 censored"), "{s}");
    assert!(s.contains("waiting (quiet) times (s): n = 1"), "{s}");
}

#[test]
fn bad_input_exits_2_and_a_missing_file_exits_1() {
    let code = |o: &Output| o.status.code().unwrap();
    assert_eq!(code(&run(&["--json", "-"], "1\n2\n")), 2); // no rule
    assert_eq!(code(&run(&["--threshold", "1", "-"], "")), 2); // empty
    assert_eq!(code(&run(&["--threshold", "1", "-"], "1\nx\n")), 2);
    assert_eq!(code(&run(&["--threshold", "1", "-"], "1\nnan\n")), 2); // missing
    assert_eq!(
        code(&run(
            &["--time-column", "--threshold", "1", "-"],
            "0,1\n0,2\n"
        )),
        2
    );
    assert_eq!(
        code(&run(&["--threshold", "1", "--dt", "0", "-"], "1\n")),
        2
    );
    assert_eq!(
        code(&run(&["--threshold", "1", "/nonexistent/x.csv"], "")),
        1
    );
    // A missing value under --missing inactive is accepted.
    let v = json(&run(
        &["--threshold", "1", "--missing", "inactive", "--json", "-"],
        "0\nnan\n2\n0\n",
    ));
    assert_eq!(v["bursts"].as_array().unwrap().len(), 1);
}

#[test]
fn a_table_of_several_columns_needs_column_or_time_column_instead_of_its_first_being_read() {
    // Regression: a camera.csv (time, crossings) read without --time-column
    // had its times taken for the activity: one burst from the second frame
    // to the end, whatever the grains did.
    let camera = "time,crossings\n0,0\n0.5,3\n1,0\n1.5,0\n2,4\n2.5,0\n";
    let out = run(&["--threshold", "0", "--json", "-"], camera);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("line 2: 2 columns") && err.contains("--column"),
        "{err}"
    );
    let timed = json(&run(
        &["--time-column", "--threshold", "0", "--json", "-"],
        camera,
    ));
    for column in ["2", "crossings"] {
        let v = json(&run(
            &[
                "--column",
                column,
                "--dt",
                "1/2",
                "--threshold",
                "0",
                "--json",
                "-",
            ],
            camera,
        ));
        assert_eq!(v["bursts"], timed["bursts"], "--column {column}");
        let b = v["bursts"].as_array().unwrap();
        assert_eq!(b.len(), 2);
        assert_eq!(b[1]["start"], 2.0);
    }
    // With --time-column the values may be named too, not the times.
    let named = json(&run(
        &[
            "--time-column",
            "--column",
            "crossings",
            "--threshold",
            "0",
            "--json",
            "-",
        ],
        camera,
    ));
    assert_eq!(named["bursts"], timed["bursts"]);
    let bad: [&[&str]; 4] = [
        &["--time-column", "--column", "1"],
        &["--time-column", "--column", "time"],
        &["--column", "count"],
        &["--column", "3"],
    ];
    for bad in bad {
        let out = run(&[bad, &["--threshold", "0", "-"]].concat(), camera);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn json_output_is_byte_identical_across_runs() {
    let x: Vec<f64> = (0..3000).map(|k| ((k * 7919) % 97) as f64).collect();
    let a = run(
        &[
            "--increment",
            "40",
            "--gap",
            "0.1",
            "--dt",
            "1/100",
            "--json",
            "-",
        ],
        &lines(&x),
    );
    let b = run(
        &[
            "--increment",
            "40",
            "--gap",
            "0.1",
            "--dt",
            "1/100",
            "--json",
            "-",
        ],
        &lines(&x),
    );
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
}

/// 199 bursts of sizes and gaps that vary: enough for every fit.
fn bursty_series() -> Vec<f64> {
    let mut x = Vec::new();
    for k in 1..200 {
        x.extend(std::iter::repeat_n(k as f64, 1 + k % 7));
        x.extend(std::iter::repeat_n(0.0, 1 + (k * 13) % 11));
    }
    x
}

#[test]
fn fit_flag_adds_size_and_waiting_fits_or_reports_why_not() {
    let x = bursty_series();
    let out = run(&["--threshold", "0.5", "--fit", "--json", "-"], &lines(&x));
    assert!(out.status.success());
    let v = json(&out);
    for key in ["size", "waiting", "waiting_censored"] {
        let fit = &v["fits"][key];
        assert!(
            fit["alpha"].is_number() || fit["error"].is_string(),
            "{key}: {fit}"
        );
    }
    // The series ends in a quiet stretch: its one censored wait. The fit
    // with it has its own xmin (KS against Kaplan–Meier) and, under
    // `at_plain_xmin`, the plain fit's.
    assert_eq!(
        v["censored_waiting_times"].as_array().map(Vec::len),
        Some(1)
    );
    let (plain, censored) = (&v["fits"]["waiting"], &v["fits"]["waiting_censored"]);
    assert!(
        plain["alpha"].is_number() && censored["ks"].is_number(),
        "{}",
        v["fits"]
    );
    let same = &censored["at_plain_xmin"];
    assert_eq!(plain["xmin"], same["xmin"]);
    assert_eq!(plain["ntail"], same["completed"]);
}

#[test]
fn compare_flag_tests_every_fit_against_the_alternatives_and_needs_fit() {
    let x = bursty_series();
    let args = ["--threshold", "0.5", "--fit", "--json", "-"];
    let plain = json(&run(&args, &lines(&x)));
    let v = json(&run(
        &["--threshold", "0.5", "--fit", "--compare", "--json", "-"],
        &lines(&x),
    ));
    for key in ["size", "waiting", "waiting_censored"] {
        let (fit, before) = (&v["fits"][key], &plain["fits"][key]);
        assert_eq!(fit["alpha"], before["alpha"], "{key}: the fit is the same");
        assert!(
            before.get("compare").is_none(),
            "{key}: no compare without the flag"
        );
        for alt in [
            "exponential",
            "stretched_exponential",
            "lognormal",
            "truncated_power_law",
        ] {
            let c = &fit["compare"][alt];
            assert!(
                c["R"].is_number() || c["error"].is_string(),
                "{key} {alt}: {c}"
            );
        }
    }
    // The censored fit's alternatives are fitted with the censored wait.
    let (w, wc) = (&v["fits"]["waiting"], &v["fits"]["waiting_censored"]);
    assert_ne!(w["compare"]["exponential"], wc["compare"]["exponential"]);
    let out = run(&["--compare", "-"], &lines(&x));
    assert_eq!(out.status.code(), Some(2), "--compare without --fit");
}

/// Regression: a sample too small to fit used to fail the whole command, so
/// the bursts that were found were lost; now the fit says why instead.
#[test]
fn fit_flag_on_too_few_bursts_still_reports_the_bursts() {
    let x = lines(&[0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 3.0, 0.0]);
    let out = run(&["--threshold", "0.5", "--fit", "--json", "-"], &x);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    assert_eq!(v["bursts"].as_array().map(Vec::len), Some(3));
    assert!(v["fits"]["size"]["error"].is_string(), "{}", v["fits"]);
}

#[test]
fn inter_onset_gap_convention_separates_one_sample_earlier() {
    // Active, 2 quiet samples, active; gap 2 s at dt 1 s.
    let x = lines(&[0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let q = json(&run(
        &["--threshold", "0.5", "--gap", "2", "--json", "-"],
        &x,
    ));
    assert_eq!(q["bursts"].as_array().unwrap().len(), 1);
    let o = json(&run(
        &[
            "--threshold",
            "0.5",
            "--gap",
            "2",
            "--gap-convention",
            "inter-onset",
            "--json",
            "-",
        ],
        &x,
    ));
    assert_eq!(o["bursts"].as_array().unwrap().len(), 2);
    assert_eq!(o["waiting_times"], serde_json::json!([2.0]));
}

#[test]
fn onset_trend_pools_the_records_fractions_and_reports_each_record() {
    // c: a burst, 1 s, a burst, 1 s, a burst, 8 s: onsets at 1 and 2 of 10 s
    // of quiet after the first burst. d: a burst, 8 s, a burst, 2 s: 8 of 10.
    let mut xc = vec![2.0, 0.0, 2.0, 0.0, 2.0];
    xc.extend([0.0; 8]);
    let mut xd = vec![2.0];
    xd.extend([0.0; 8]);
    xd.extend([2.0, 0.0, 0.0]);
    let (dir, c, d) = two_records("trend", &xc, &xd);
    let (c, d) = (c.as_str(), d.as_str());
    let v = json(&run(&["--threshold", "1", "--json", c, d], ""));
    let t = &v["onset_trend"];
    let fractions: Vec<f64> = t["fractions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(fractions.len(), 3);
    for (got, want) in fractions.iter().zip([0.1, 0.2, 0.8]) {
        assert!((got - want).abs() < 1e-12, "{t}");
    }
    assert_eq!(
        (t["onsets"].as_u64(), t["early"].as_u64()),
        (Some(3), Some(2))
    );
    // n = 3, Σu = 1.1: Z = (1.1 − 1.5) / √(1/4) = −0.8; the exact two-sided
    // p is 2 P(S ≤ 1.1) = 2 (1.1³ − 3 · 0.1³) / 6 = 0.442667.
    assert!((t["z"].as_f64().unwrap() + 0.8).abs() < 1e-12, "{t}");
    assert!(
        (t["p_value"].as_f64().unwrap() - 1.328 / 3.0).abs() < 1e-12,
        "{t}"
    );
    // Lewis–Robinson: the waits 1, 1 (c) and 8 (d), mean 10/3, sample
    // variance (2 · (7/3)² + (14/3)²) / 2 = 49/3; CV = √(49/3) / (10/3).
    let lr = &t["lewis_robinson"];
    assert_eq!(lr["waits"], 3, "{t}");
    let cv = (49.0_f64 / 3.0).sqrt() / (10.0 / 3.0);
    assert!((lr["cv"].as_f64().unwrap() - cv).abs() < 1e-12, "{t}");
    assert!((lr["z"].as_f64().unwrap() + 0.8 / cv).abs() < 1e-12, "{t}");
    let records = v["records"].as_array().unwrap();
    assert_eq!(records[0]["onset_trend"]["onsets"], 2);
    assert_eq!(records[1]["onset_trend"]["onsets"], 1);
    // d has one wait: no coefficient of variation, and the key says why.
    assert!(records[1]["onset_trend"]["lewis_robinson"]["error"].is_string());
    // A record with no onset after its first burst has nothing to test:
    // the key says why, and the bursts are reported all the same.
    let lone = json(&run(&["--threshold", "1", "--json", "-"], "0\n2\n0\n"));
    assert!(lone["onset_trend"]["error"].is_string(), "{lone}");
    assert_eq!(lone["bursts"].as_array().unwrap().len(), 1);
    // The human summary states the test and its reading.
    let out = run(&["--threshold", "1", c, d], "");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("onset trend")
            && text.contains("Z = -0.80")
            && text.contains("Lewis–Robinson Z = -0.66")
            && text.contains("no trend"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn several_files_are_pooled_records_with_no_wait_across_them() {
    // Record a: quiet 1 s, a burst of 1 s, quiet 2 s, a burst of 1 s (open).
    // Record b: a burst of 1 s, quiet 3 s.
    let (dir, a, b) = two_records("pool", &[0.0, 5.0, 0.0, 0.0, 7.0], &[3.0, 0.0, 0.0, 0.0]);
    let (a, b) = (a.as_str(), b.as_str());
    fn args<'a>(files: &[&'a str]) -> Vec<&'a str> {
        let mut v = vec!["--threshold", "1", "--from-rest", "--json"];
        v.extend(files);
        v
    }
    let one_a = json(&run(&args(&[a]), ""));
    let one_b = json(&run(&args(&[b]), ""));
    let both = json(&run(&args(&[a, b]), ""));
    // One file: the keys as before.
    assert!(one_a.get("records").is_none() && one_a["bursts"][0].get("record").is_none());
    let bursts = both["bursts"].as_array().unwrap();
    assert_eq!(bursts.len(), 3);
    let record: Vec<_> = bursts
        .iter()
        .map(|b| b["record"].as_u64().unwrap())
        .collect();
    assert_eq!(record, [0, 0, 1]);
    // The third burst starts b at 0 s: from rest, an onset, and no wait
    // from a's last burst (that would span two records).
    assert_eq!(bursts[2]["start"], 0.0);
    assert_eq!(both["waiting_times"], serde_json::json!([2.0]));
    assert_eq!(both["onsets"], 3);
    let quiet = |v: &serde_json::Value| v["quiet_time"].as_f64().unwrap();
    assert!((quiet(&both) - (quiet(&one_a) + quiet(&one_b))).abs() <= 1e-12);
    assert!((quiet(&both) - 6.0).abs() <= 1e-12, "{both}");
    assert_eq!(both["quiet_time_per_onset"], 2.0);
    // Split, pooled: before the first bursts 1 s (a) and 0 s (b), two
    // onsets; after them 2 s (a) and 3 s (b), one onset (a's second burst).
    assert_eq!(both["first_onset"]["quiet_time"], 1.0);
    assert_eq!(both["first_onset"]["onsets"], 2);
    assert_eq!(both["between_bursts"]["quiet_time"], 5.0);
    assert_eq!(both["between_bursts"]["onsets"], 1);
    let records = both["records"].as_array().unwrap();
    assert_eq!(records[0]["file"], a);
    assert_eq!(records[1]["bursts"], 1);
    assert_eq!(records[1]["onsets"], 1);
    // Standard input only once; a bad file is named.
    let code = |o: &Output| o.status.code().unwrap();
    assert_eq!(code(&run(&args(&["-", "-"]), "1\n")), 2);
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "1\nx\n").unwrap();
    let out = run(&args(&[a, bad.to_str().unwrap()]), "");
    assert_eq!(code(&out), 2);
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.csv: line 2"));
    // The human summary names the records.
    let out = run(&["--threshold", "1", a, b], "");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("records: 2, pooled") && text.contains("record "),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_flag_draws_the_pooled_ccdfs_and_an_unwritable_folder_is_an_error() {
    let dir = std::env::temp_dir().join(format!("saltation-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // 30 bursts of growing size with growing gaps.
    let mut x = Vec::new();
    for k in 1..=30 {
        x.extend(std::iter::repeat_n(0.0, k));
        x.push(k as f64);
    }
    let file = dir.join("x.txt");
    std::fs::write(&file, lines(&x)).unwrap();
    let plots = dir.join("plots");
    let (f, p) = (file.to_str().unwrap(), plots.to_str().unwrap());
    let v = json(&run(
        &["--threshold", "0", "--fit", "--json", "--plot", p, f, f],
        "",
    ));
    assert_eq!(v["bursts"].as_array().unwrap().len(), 60);
    for name in ["burst_sizes.svg", "waiting_times.svg"] {
        let svg = std::fs::read_to_string(plots.join(name)).unwrap();
        assert!(svg.contains("<svg") && svg.contains("α ="), "{name}");
    }
    // A folder that cannot be made (under a file): exit 1, the file named.
    let under_file = file.join("plots");
    let out = run(
        &[
            "--threshold",
            "0",
            "--plot",
            under_file.to_str().unwrap(),
            f,
        ],
        "",
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("x.txt"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// 150 bursts of two samples, the quiet gaps between them drawn from
/// `gap(u)` at the points of the golden-ratio sequence.
fn gapped_series(gap: impl Fn(f64) -> usize) -> Vec<f64> {
    let mut x = Vec::new();
    for k in 1..=150 {
        let u = (k as f64 * 0.618_033_988_7).fract();
        x.extend([1.0, 1.0]);
        x.extend(std::iter::repeat_n(0.0, gap(u)));
    }
    x
}

#[test]
fn poisson_null_tells_memoryless_waits_from_heavy_tailed_ones() {
    let exponential = gapped_series(|u| (20.0 * -(1.0 - u).ln()).ceil() as usize);
    let heavy = gapped_series(|u| (5.0 * (1.0 - u).powf(-1.0 / 0.8)).ceil() as usize);
    let null_at = |x: &[f64], seed: &str, rate: &str| {
        let args = [
            "--threshold",
            "0.5",
            "--fit",
            "--compare",
            "--poisson-null",
            "300",
            "--seed",
            seed,
            "--poisson-rate",
            rate,
            "--json",
            "-",
        ];
        let v = json(&run(&args, &lines(x)));
        let w = &v["fits"]["waiting_censored"];
        assert_eq!(w["poisson_null"]["r"], w["compare"]["exponential"]["R"]);
        assert_eq!(w["poisson_null"]["replicates"], 300);
        assert_eq!(w["poisson_null"]["rates"], rate);
        w["poisson_null"].clone()
    };
    let null = |x: &[f64], seed: &str| null_at(x, seed, "per-record");
    // Measured: p = 0.61 for the exponential gaps, 1/301 (none of the 300
    // Poisson records as far from the exponential) for the heavy ones.
    let (e, h) = (null(&exponential, "1"), null(&heavy, "1"));
    assert!(e["p"].as_f64().unwrap() > 0.2, "{e}");
    assert!(h["p"].as_f64().unwrap() < 0.02, "{h}");
    // One record: its own rate, the mean of its quiet time per onset.
    assert_eq!(e["mean_waits"].as_array().map(Vec::len), Some(1));
    // The same seed, the same p; the flag needs --compare.
    assert_eq!(null(&exponential, "1"), e);
    // One record: its own rate is the pooled one, so the same draws.
    let pooled = null_at(&exponential, "1", "pooled");
    assert_eq!(
        (&pooled["p"], &pooled["mean_waits"]),
        (&e["p"], &e["mean_waits"])
    );
    let out = run(
        &["--threshold", "0.5", "--fit", "--poisson-null", "10", "-"],
        "",
    );
    assert!(!out.status.success());
    // No replicates, or a rate of no kind, is refused before reading.
    for bad in [
        &["--poisson-null", "0"][..],
        &["--poisson-null", "10", "--poisson-rate", "mean"],
    ] {
        let mut args = vec!["--threshold", "0.5", "--fit", "--compare"];
        args.extend_from_slice(bad);
        args.push("-");
        let out = run(&args, &lines(&exponential));
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn poisson_null_pools_the_rates_of_several_records_when_asked() {
    // Two records of memoryless gaps, one with twice the other's rate:
    // per record each its own mean wait, pooled one for both.
    let fast = gapped_series(|u| (10.0 * -(1.0 - u).ln()).ceil() as usize);
    let slow = gapped_series(|u| (20.0 * -(1.0 - u).ln()).ceil() as usize);
    let (dir, a, b) = two_records("poisson-rates", &fast, &slow);
    // The two records with 50 replicates at `rate`, and `more` flags.
    let with = |rate: &str, more: &[&str]| {
        let mut args = vec![a.as_str(), b.as_str(), "--threshold", "0.5", "--fit"];
        args.extend(["--compare", "--poisson-null", "50", "--poisson-rate", rate]);
        args.extend_from_slice(more);
        run(&args, "")
    };
    let means = |rate: &str| {
        let v = json(&with(rate, &["--json"]));
        let m = &v["fits"]["waiting_censored"]["poisson_null"]["mean_waits"];
        let m: Vec<f64> = m
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        m
    };
    let own = means("per-record");
    assert!(own[1] > 1.5 * own[0], "{own:?}");
    let pooled = means("pooled");
    assert_eq!(pooled[0].to_bits(), pooled[1].to_bits());
    assert!(
        own[0] < pooled[0] && pooled[0] < own[1],
        "{own:?} {pooled:?}"
    );
    // The human summary says it in a line of its own.
    let out = with("pooled", &[]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("against memoryless onsets (pooled rates): Monte Carlo p = "),
        "{text}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn poisson_null_ends_when_a_record_is_one_burst_from_its_start() {
    // Regression: with --from-rest a record active from its first sample
    // has one onset and no quiet time, a mean wait of 0 s; the first
    // version of --poisson-null drew waits of 0 s for it without end.
    let gaps = gapped_series(|u| (20.0 * -(1.0 - u).ln()).ceil() as usize);
    let (dir, a, b) = two_records("poisson-busy", &gaps, &[1.0; 50]);
    let args = [
        a.as_str(),
        b.as_str(),
        "--threshold",
        "0.5",
        "--from-rest",
        "--fit",
        "--compare",
        "--poisson-null",
        "20",
        "--json",
    ];
    let v = json(&run(&args, ""));
    let null = &v["fits"]["waiting_censored"]["poisson_null"];
    assert_eq!(null["mean_waits"][1], 0.0, "{null}");
    assert_eq!(null["replicates"], 20);
    std::fs::remove_dir_all(dir).unwrap();
}
