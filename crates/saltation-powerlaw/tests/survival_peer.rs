//! The Kaplan–Meier estimate against lifelines on a fixed fixture
//! (`tests/fixtures/make_km_fixture.py`; this test needs no peer).

use saltation_powerlaw::survival::Survival;

fn field(name: &str) -> Vec<f64> {
    let text = include_str!("fixtures/km_lifelines.txt");
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix(name).map(str::trim))
        .unwrap_or_else(|| panic!("no {name} in the fixture"));
    line.trim_matches(['[', ']'])
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect()
}

#[test]
fn kaplan_meier_matches_lifelines_with_ties_and_censored_ties() {
    let s = Survival::kaplan_meier(&field("completed "), &field("censored ")).unwrap();
    assert_eq!(s.time, field("times "));
    let at_risk: Vec<usize> = field("at_risk ").iter().map(|&n| n as usize).collect();
    assert_eq!(s.at_risk, at_risk);
    for (what, ours, theirs) in [
        ("survival", &s.survival, field("survival ")),
        ("std_error", &s.std_error, field("std_error ")),
    ] {
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a - b).abs() <= 1e-12, "{what}: {a} against lifelines' {b}");
        }
    }
    assert_eq!(s.median(), Some(field("median ")[0]));
}
