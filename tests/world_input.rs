//! Bad input in the world sections: each a clear error naming the file, the line and the
//! key (exit 2 from the CLI), never a panic.

mod common;
use common::{line_of, multirotor_lattice, parse};
use swarmlight::Error;

fn with(section: &str) -> String {
    multirotor_lattice(50, 20.0).replace("[initial]", &format!("{section}\n[initial]"))
}

fn invalid(section: &str, key: &str, needle: &str, says: &str) {
    let text = with(section);
    common::assert_invalid_at(parse(&text), &text, key, needle, says);
}

#[test]
fn world_sections_refuse_bad_values_with_file_line_and_key() {
    invalid(
        "[wind]\nturbulence = \"stormy\"",
        "wind.turbulence",
        "stormy",
        "allowed: none, light, moderate, severe",
    );
    invalid(
        "[wind]\nmean_mps = [1.0, 2.0]",
        "wind.mean_mps",
        "mean_mps",
        "three finite numbers",
    );
    invalid(
        "[wind]\nmean_mps = [45.0, 0.0, 0.0]",
        "wind.mean_mps",
        "mean_mps",
        "up to 30 m/s",
    );
    invalid(
        "[wind]\ngusts = [{ start_s = 18.0, duration_s = 4.0, peak_mps = [6.0, 0.0, 0.0] }]",
        "wind.gusts[0].start_s",
        "gusts",
        "inside the run",
    );
    invalid(
        "[wind]\ngusts = [{ start_s = 1.0, duration_s = -4.0, peak_mps = [6.0, 0.0, 0.0] }]",
        "wind.gusts[0].duration_s",
        "gusts",
        "> 0",
    );
    invalid(
        "[faults]\nlink_drop = 1.5",
        "faults.link_drop",
        "link_drop",
        "probability in [0, 1]",
    );
    invalid(
        "[faults]\nlink_drop = -0.1",
        "faults.link_drop",
        "link_drop",
        "probability in [0, 1]",
    );
    invalid(
        "[faults]\nlink_drop = 0.9\nlink_burst_s = 0.02",
        "faults.link_drop",
        "link_drop",
        "longer bursts",
    );
    invalid(
        "[faults]\ndrones = [{ id = 50, at_s = 3.0, mode = \"fall\" }]",
        "faults.drones[0].id",
        "drones =",
        "ids run from 0 to 49",
    );
    invalid(
        "[faults]\ndrones = [{ id = 3, at_s = 3.0, mode = \"explode\" }]",
        "faults.drones[0].mode",
        "drones =",
        "allowed: hover, land, fall",
    );
    invalid(
        "[faults]\ndrones = [{ id = 3, at_s = 25.0, mode = \"fall\" }]",
        "faults.drones[0].at_s",
        "drones =",
        "after the end",
    );
    invalid(
        "[faults]\nfailure_rate_per_hour = -1.0",
        "faults.failure_rate_per_hour",
        "failure_rate",
        ">= 0",
    );
    invalid(
        "[position_error]\nkind = \"galileo\"",
        "position_error.kind",
        "galileo",
        "allowed: rtk_fixed, rtk_float, gnss",
    );
    invalid(
        "[position_error]\nsigma_m = -0.5",
        "position_error.sigma_m",
        "sigma_m",
        ">= 0",
    );
    invalid(
        "[position_error]\ntau_s = 0.0",
        "position_error.tau_s",
        "tau_s",
        "> 0",
    );
    // non-finite and unknown keys
    invalid(
        "[position_error]\nsigma_m = nan",
        "position_error.sigma_m",
        "sigma_m",
        "finite",
    );
    let text = with("[wind]\nspeed = 3.0");
    match parse(&text) {
        Err(Error::Parse { line, message, .. }) => {
            assert!(message.contains("speed"), "{message}");
            assert_eq!(line, Some(line_of(&text, "speed = 3.0")));
        }
        other => panic!("unknown key accepted or wrong error: {other:?}"),
    }
    // integral action is the PH law's
    let cb = multirotor_lattice(50, 20.0).replace("kind = \"ph\"", "kind = \"cb\"\nki = 0.5");
    assert!(matches!(parse(&cb), Err(Error::Invalid { key, .. }) if key == "controller.ki"));
}

#[test]
fn a_show_failure_after_its_end_names_file_line_and_key() {
    use swarmlight::show::{file::Show, fly, plan};
    let text = r#"
name = "late"
[drones]
count = 20
[faults]
drones = [{ id = 3, at_s = 9999.0, mode = "hover" }]
[[scene]]
formation = { kind = "ring", radius_m = 20.0 }
center = [0.0, 0.0, 30.0]
"#;
    let sh = Show::from_toml(text, std::path::Path::new("late.toml")).unwrap();
    let p = plan::plan(&sh).unwrap();
    match fly::scenario(&sh, &p) {
        Err(Error::Invalid {
            key, line, message, ..
        }) => {
            assert_eq!(key, "faults.drones[0].at_s");
            assert_eq!(line, Some(line_of(text, "drones = [")));
            assert!(message.contains("after the end of the run"), "{message}");
        }
        other => panic!("accepted or wrong error: {:?}", other.map(|s| s.name)),
    }
}

#[test]
fn planning_refuses_unknown_profiles_and_bad_jerk() {
    use swarmlight::show::file::Show;
    let show = |planning: &str| {
        let text = format!(
            "name = \"p\"\n[drones]\ncount = 10\n[planning]\n{planning}\n[[scene]]\nformation = {{ kind = \"ring\", radius_m = 20.0 }}\ncenter = [0.0, 0.0, 30.0]\n"
        );
        (Show::from_toml(&text, std::path::Path::new("p.toml")), text)
    };
    for (planning, key, says) in [
        (
            "profile = \"trapezoid\"",
            "planning.profile",
            "allowed: quintic, scurve",
        ),
        ("jerk_mps3 = -1.0", "planning.jerk_mps3", "> 0"),
    ] {
        let (r, text) = show(planning);
        match r {
            Err(Error::Invalid {
                key: k,
                line,
                message,
                ..
            }) => {
                assert_eq!(k, key);
                assert_eq!(line, Some(line_of(&text, planning)));
                assert!(message.contains(says), "{message}");
            }
            other => panic!("{planning}: {:?}", other.map(|s| s.name)),
        }
    }
}

/// `[safety]`: an unknown filter, a negative margin, a sensing radius not beyond the safety
/// distance, the filter on a fixed-wing, `min_distance_m` in a show: file, line and key.
#[test]
fn safety_section_refuses_bad_values_with_file_line_and_key() {
    invalid(
        "[safety]\nfilter = \"qp\"",
        "safety.filter",
        "filter",
        "allowed: none, cbf",
    );
    invalid(
        "[safety]\nfilter = \"cbf\"\nmargin_m = -0.5",
        "safety.margin_m",
        "margin_m",
        ">= 0",
    );
    invalid(
        "[safety]\nfilter = \"cbf\"\nsensing_radius_m = 2.5",
        "safety.sensing_radius_m",
        "sensing_radius_m",
        "must exceed the safety distance 3.50 m",
    );
    // RTK float widens the safety distance: 3 + 0.5 + 3 √2 0.3 = 4.77 m.
    invalid(
        "[position_error]\nkind = \"rtk_float\"\n[safety]\nfilter = \"cbf\"\nsensing_radius_m = 4.5",
        "safety.sensing_radius_m",
        "sensing_radius_m",
        "4.77 m",
    );
    let fw = swarmlight::bench::scenario(20, Some("[safety]\nfilter = \"cbf\"\n"));
    match fw {
        Err(Error::Invalid { key, message, .. }) => {
            assert_eq!(key, "safety.filter");
            assert!(message.contains("multirotor"), "{message}");
        }
        other => panic!("fixed-wing with the filter: {:?}", other.map(|_| ())),
    }
    let show = "name = \"p\"\n[drones]\ncount = 10\n[safety]\nmin_distance_m = 4.0\n[[scene]]\nformation = { kind = \"ring\", radius_m = 20.0 }\ncenter = [0.0, 0.0, 30.0]\n";
    common::assert_invalid_at(
        swarmlight::show::file::Show::from_toml(show, std::path::Path::new("p.toml")),
        show,
        "safety.min_distance_m",
        "min_distance_m",
        "limits.min_distance_m",
    );
}

/// A formation closer than the filter's safety distance is flown, with a warning that says
/// so and what to change.
#[test]
fn a_formation_inside_the_safety_distance_is_warned_about() {
    let text = "[vehicle]\nkind = \"multirotor\"\n[controller]\nkind = \"ph\"\n[graph]\nkind = \"ring\"\n[leader]\nkind = \"hold\"\nposition = [0.0, 0.0, 50.0]\n[formation]\nkind = \"ring\"\ncount = 24\nradius_m = 12.0\n";
    let calm = parse(text).unwrap();
    assert!(calm.warnings.is_empty(), "{:?}", calm.warnings);
    let sc = parse(&format!("{text}[safety]\nfilter = \"cbf\"\n")).unwrap();
    assert!(
        sc.warnings
            .iter()
            .any(|w| w.contains("3.13 m apart") && w.contains("D_s = 3.50 m")),
        "{:?}",
        sc.warnings
    );
}

/// A show file is parsed once, when it is read: a world or filter key that is wrong
/// whatever the plan is refused by `Show::from_toml`, naming its line, not later when the
/// plan is flown (before the sections were parsed once, both passed `from_toml`).
#[test]
fn a_shows_world_and_filter_are_checked_when_the_file_is_read() {
    use swarmlight::show::file::Show;
    let base = "name = \"early\"\n[drones]\ncount = 20\n[[scene]]\nformation = { kind = \"ring\", radius_m = 20.0 }\ncenter = [0.0, 0.0, 30.0]\n";
    for (section, key, says) in [
        (
            "[wind]\nmean_mps = [35.0, 0.0, 0.0]\n",
            "wind.mean_mps",
            "allowed up to 30 m/s",
        ),
        (
            "[safety]\nsensing_radius_m = 3.0\n",
            "safety.sensing_radius_m",
            "must exceed the safety distance",
        ),
        (
            "[position_error]\nevents = [{ start_s = 10.0, duration_s = 5.0, fallback = \"rtk_float\", fraction = 1.5 }]\n",
            "position_error.events[0].fraction",
            "a share of the drones",
        ),
    ] {
        let text = format!("{base}{section}");
        let first = section.lines().nth(1).unwrap();
        let r = Show::from_toml(&text, std::path::Path::new("early.toml"));
        common::assert_invalid_at(r, &text, key, first, says);
    }
}
