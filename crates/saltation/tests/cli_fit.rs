//! `saltation fit` through the built binary: flags, JSON keys, stdin, errors.

mod common;

fn sample_text(n: usize) -> String {
    // Deterministic power-law quantiles, alpha = 2.5, xmin = 1, plus a small body.
    let mut s = String::from("# a comment\n\n");
    for i in 0..n {
        let x = (1.0 - (i as f64 + 0.5) / n as f64).powf(-1.0 / 1.5);
        s.push_str(&format!("{x}\n"));
    }
    for i in 0..50 {
        s.push_str(&format!("{}\n", 0.2 + i as f64 * 0.01));
    }
    s
}

fn run(args: &[&str], stdin: &str) -> (i32, String, String) {
    let out = common::run_saltation("fit", args, stdin);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn json_from_stdin_has_exactly_the_contract_keys() {
    let (code, out, err) = run(&["--json", "-"], &sample_text(500));
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "alpha", "ks", "loglik", "n", "ntail", "p", "sigma", "xmax", "xmin"
        ]
    );
    assert!(v["p"].is_null() && v["xmax"].is_null());
    assert_eq!(v["n"], 550);
    assert!((v["alpha"].as_f64().unwrap() - 2.5).abs() < 0.1);
    assert_eq!(out.trim().lines().count(), 1);
}

#[test]
fn json_output_equals_fit_json_of_the_library() {
    let text = sample_text(300);
    let sample: Vec<f64> = text.lines().filter_map(|l| l.trim().parse().ok()).collect();
    let (code, out, _) = run(&["--json", "-"], &text);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v, saltation::cli::fit::fit_json(&sample, false).unwrap());
}

#[test]
fn bootstrap_and_compare_fill_p_and_compare_keys_reproducibly() {
    let dir = std::env::temp_dir().join(format!("saltation-cli-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sample.csv");
    let mut csv = String::from("size,duration\n");
    for line in sample_text(400)
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
    {
        csv.push_str(&format!("{line},7\n"));
    }
    std::fs::write(&path, csv).unwrap();
    let p = path.to_str().unwrap();
    let args = ["--json", "--bootstrap", "50", "--seed", "3", "--compare", p];
    let (code, out, err) = run(&args, "");
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let pv = v["p"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&pv));
    for (alt, params) in [
        ("exponential", &["lambda"][..]),
        ("stretched_exponential", &["lambda", "beta"][..]),
        ("lognormal", &["mu", "sigma"][..]),
        ("truncated_power_law", &["alpha", "lambda"][..]),
    ] {
        let o = &v["compare"][alt];
        assert!(o["R"].is_f64() && o["p"].is_f64(), "{alt}: {o}");
        assert!(o["at_bound"].is_boolean(), "{alt}: {o}");
        for k in params {
            assert!(o[*k].is_f64(), "{alt} lacks {k}");
        }
    }
    assert!(v["compare"]["exponential"]["R"].as_f64().unwrap() > 0.0);
    // A pure power-law tail: the lognormal can only imitate it on its bounds, and says so.
    assert_eq!(v["compare"]["lognormal"]["at_bound"], true);
    assert_eq!(v["compare"]["exponential"]["at_bound"], false);
    let (_, again, _) = run(&args, "");
    assert_eq!(out, again, "same seed, same output");
    // The human report mentions the same numbers.
    let (code, human, _) = run(&["--xmin", "1", p], "");
    assert_eq!(code, 0);
    assert!(human.contains("alpha") && human.contains("(fixed)"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn discrete_and_xmax_flags_are_honoured() {
    let text: String = (0..300)
        .map(|i| format!("{}\n", 1 + (i * i) % 37))
        .collect();
    let (code, out, err) = run(&["--json", "--discrete", "--xmax", "30", "-"], &text);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["xmax"], 30.0);
    assert!(v["alpha"].as_f64().unwrap().is_finite());
    let (code, out, err) = run(&["--json", "--discrete", "--compare", "-"], &text);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!(v["compare"]["exponential"]["R"].is_f64());
    let (code, _, _) = run(&["--compare", "--xmax", "30", "-"], &text);
    assert_eq!(code, 2);
}

#[test]
fn bad_input_is_an_error_that_names_the_line() {
    let (code, _, err) = run(&["-"], "1.0\n2.0\nbanana\n");
    assert_eq!(code, 2);
    assert!(err.contains("line 3"), "{err}");
    let (code, _, err) = run(&["--discrete", "-"], &"1.5\n".repeat(20));
    assert_eq!(code, 2);
    assert!(err.contains("integer"), "{err}");
    let (code, _, err) = run(&["-"], "");
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = run(&["-"], "1\nnan\n");
    assert_eq!(code, 2);
    assert!(err.contains("line 2"), "{err}");
    let (code, _, _) = run(&["/nonexistent/file"], "");
    assert_eq!(code, 1);
}

#[test]
fn a_value_the_law_refuses_is_told_by_its_line_not_its_index() {
    // Was "value 3 is -1": the 0-based index of the sample, the file unnamed.
    let (code, _, err) = run(&["-"], "# sizes\n1\n2\n\n3\n-1\n");
    assert_eq!(code, 2);
    assert!(err.contains("-: line 6: -1"), "{err}");
    let (code, _, err) = run(&["--discrete", "-"], "size\n1\n2\n2.5\n");
    assert_eq!(code, 2);
    assert!(err.contains("-: line 4: 2.5 is not an integer"), "{err}");
}

#[test]
fn a_one_column_file_with_a_header_is_read_as_the_simulators_waiting_times_csv_is_written() {
    // Regression: `saltation fit run1/waiting_times.csv` (header
    // `waiting_time`) failed with "line 1: not a number".
    let body = sample_text(500);
    let (code, plain, err) = run(&["--json", "-"], &body);
    assert_eq!(code, 0, "{err}");
    let (code, headed, err) = run(&["--json", "-"], &format!("waiting_time\n{body}"));
    assert_eq!(code, 0, "{err}");
    assert_eq!(headed, plain);
}

#[test]
fn column_flag_fits_the_column_named_or_numbered_and_the_report_says_which() {
    // ids in the first column, the sample in the second: the default reads
    // the first numeric column (the CLI contract), --column the other.
    let sample: Vec<String> = sample_text(500)
        .lines()
        .filter(|l| l.parse::<f64>().is_ok())
        .map(str::to_owned)
        .collect();
    let table: String = std::iter::once("id,size".to_owned())
        .chain(
            sample
                .iter()
                .enumerate()
                .map(|(i, x)| format!("{},{x}", i + 1)),
        )
        .map(|l| l + "\n")
        .collect();
    let alone = run(&["--json", "-"], &sample.join("\n"));
    let by_name = run(&["--json", "--column", "size", "-"], &table);
    let by_number = run(&["--json", "--column", "2", "-"], &table);
    assert_eq!(alone.0, 0, "{}", alone.2);
    assert_eq!(by_name.1, alone.1, "{}", by_name.2);
    assert_eq!(by_number.1, alone.1, "{}", by_number.2);
    let (code, text, err) = run(&["-"], &table);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains("sample: column 1 of the 2 of -"), "{text}");
    let (code, _, err) = run(&["--column", "sizes", "-"], &table);
    assert_eq!(code, 2);
    assert!(err.contains("no column named \"sizes\""), "{err}");
    let (code, _, _) = run(&["--column", "0", "-"], &table);
    assert_eq!(code, 2);
    let (code, _, err) = run(&["--column", "3", "-"], &table);
    assert_eq!(code, 2);
    assert!(err.contains("line 1: no column 3"), "{err}");
}

#[test]
fn censored_values_add_a_censored_fit_and_leave_the_plain_keys_alone() {
    let dir =
        std::env::temp_dir().join(format!("saltation-cli-fit-censored-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let censored = dir.join("censored.txt");
    std::fs::write(&censored, "40\n90\n0.5\n").unwrap();
    let c = censored.to_str().unwrap();
    let (code, plain, err) = run(&["--json", "-"], &sample_text(500));
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = run(&["--json", "--censored", c, "-"], &sample_text(500));
    assert_eq!(code, 0, "{err}");
    let (plain, v): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(plain.trim()).unwrap(),
        serde_json::from_str(out.trim()).unwrap(),
    );
    // The plain fit of the sample is unchanged; `censored` is new.
    for key in ["alpha", "xmin", "ntail", "ks"] {
        assert_eq!(v[key], plain[key], "{key}");
    }
    let f = &v["censored"];
    // 40 and 90 are in the tail (xmin ≈ 1), 0.5 is below it.
    assert_eq!(f["censored"], 2, "{f}");
    let alpha = f["alpha"].as_f64().unwrap();
    assert!(
        alpha < plain["alpha"].as_f64().unwrap() && alpha > 2.0,
        "{f}"
    );
    // With --xmin the censored fit keeps it.
    let (code, out, err) = run(
        &["--json", "--xmin", "2", "--censored", c, "-"],
        &sample_text(500),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["censored"]["xmin"], 2.0);
    // What is not implemented with censoring is refused by name, and a
    // negative censored value is a bad input, not a fit.
    let (code, _, err) = run(&["--censored", c, "--xmax", "50", "-"], &sample_text(500));
    assert!(code != 0 && err.contains("--xmax"), "{err}");
    // --compare gives the censored fit its own comparisons, beside the plain ones.
    let (code, out, err) = run(
        &["--json", "--compare", "--censored", c, "-"],
        &sample_text(500),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    for alt in [
        "exponential",
        "stretched_exponential",
        "lognormal",
        "truncated_power_law",
    ] {
        let (plain, cut) = (&v["compare"][alt], &v["censored"]["compare"][alt]);
        assert!(plain["R"].is_f64() && cut["R"].is_f64(), "{alt}: {v}");
        assert_ne!(
            plain["loglik"], cut["loglik"],
            "{alt}: the censored values changed nothing"
        );
    }
    // A power-law sample: the exponential loses with or without the censored values.
    assert!(
        v["censored"]["compare"]["exponential"]["R"]
            .as_f64()
            .unwrap()
            > 2.0,
        "{v}"
    );
    let (code, text, err) = run(&["--compare", "--censored", c, "-"], &sample_text(500));
    assert_eq!(code, 0, "{err}");
    assert_eq!(text.matches("[censored]").count(), 4, "{text}");
    // --bootstrap gives the censored fit its p-value, reproducibly.
    let args = [
        "--json",
        "--xmin",
        "1",
        "--bootstrap",
        "20",
        "--seed",
        "4",
        "--censored",
        c,
        "-",
    ];
    let (code, a, err) = run(&args, &sample_text(500));
    assert_eq!(code, 0, "{err}");
    let (_, b, _) = run(&args, &sample_text(500));
    assert_eq!(a, b);
    let v: serde_json::Value = serde_json::from_str(a.trim()).unwrap();
    let p = v["censored"]["p"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&p), "{v}");
    std::fs::write(&censored, "-3\n").unwrap();
    let (code, _, err) = run(&["--censored", c, "-"], &sample_text(500));
    assert!(code != 0 && err.contains("-3"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
