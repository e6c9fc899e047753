//! Structural checks of the workspace that users rely on.

/// The dependency rules of the design: the burst detector and the power-law
/// fitter work on any data, so they depend on no crate of ours; wind and
/// turbulence do not depend on the DEM; only the facade depends on several.
#[test]
fn crate_dependency_rules_hold() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../crates");
    let ours = [
        "saltation",
        "saltation-dem",
        "saltation-wind",
        "saltation-turbulence",
        "saltation-bursts",
        "saltation-powerlaw",
    ];
    let deps_of = |krate: &str| -> Vec<String> {
        let manifest = std::fs::read_to_string(format!("{root}/{krate}/Cargo.toml"))
            .unwrap_or_else(|e| panic!("reading {krate}/Cargo.toml: {e}"));
        // Every dependency table ([dependencies], [dev-dependencies], ...).
        let mut in_deps = false;
        let mut found = Vec::new();
        for line in manifest.lines() {
            let line = line.trim();
            if line.starts_with('[') {
                in_deps = line.contains("dependencies");
                continue;
            }
            if !in_deps {
                continue;
            }
            let name = line.split(['=', '.', ' ']).next().unwrap_or("");
            if ours.contains(&name) && !found.iter().any(|f| f == name) {
                found.push(name.to_owned());
            }
        }
        found
    };
    for standalone in ["saltation-bursts", "saltation-powerlaw"] {
        assert!(
            deps_of(standalone).is_empty(),
            "{standalone} must not depend on crates of this workspace: {:?}",
            deps_of(standalone)
        );
    }
    for krate in ["saltation-wind", "saltation-turbulence"] {
        assert!(
            !deps_of(krate).contains(&"saltation-dem".to_owned()),
            "{krate} must not depend on saltation-dem"
        );
    }
    for krate in &ours[1..] {
        assert!(
            deps_of(krate).len() <= 1,
            "only the facade may depend on several crates of ours; {krate}: {:?}",
            deps_of(krate)
        );
    }
    assert_eq!(
        deps_of("saltation").len(),
        5,
        "the facade wires all five crates"
    );
}
