//! `limits.min_vertical_m` in the planner (src/show/stacked.rs `kept`): a transition whose
//! distance-optimal assignment crosses one drone over another 3.5 m above it keeps the 3 m
//! sphere but not the ellipsoid 3 m wide and 6 m tall; with the vertical minimum set, the
//! planner's assignment, closest approaches and delays keep the ellipsoid all show long.

mod common;
use glam::DVec3;
use swarmlight::show::{file::Show, plan, stacked};

/// Two drones: `a` (rel. (-1.5, 0, -2), (1.5, 0, 2)) then `b` ((1.5, 0, -1.5),
/// (-1.5, 0, 1.5)) about 40 m. The squared-distance optimum goes across (18.5 m² against
/// 24.5): the lines meet halfway 3.5 m apart, straight one above the other. With z halved
/// (3 / 6) the optimum is the other way (6.1 against 18.1 m²).
fn show(dir: &std::path::Path, tall: Option<f64>) -> Show {
    std::fs::write(dir.join("a.csv"), "x,y,z\n5,0,35\n8,0,39\n").unwrap();
    std::fs::write(dir.join("b.csv"), "x,y,z\n7,0,38\n4,0,41\n").unwrap();
    let limits = tall.map_or(String::new(), |v| format!("min_vertical_m = {v}\n"));
    let text = format!(
        r#"name = "crossing"
[drones]
count = 2
[limits]
min_distance_m = 3.0
{limits}
[[scene]]
name = "a"
formation = {{ kind = "points", path = "a.csv" }}
center = [0.0, 0.0, 40.0]
hold_s = 2.0
[[scene]]
name = "b"
formation = {{ kind = "points", path = "b.csv" }}
center = [0.0, 0.0, 40.0]
hold_s = 2.0
"#
    );
    let path = dir.join("crossing.toml");
    std::fs::write(&path, &text).unwrap();
    Show::from_toml(&text, &path).unwrap()
}

/// The plan's smallest distance in the ellipsoid 3 m wide and 6 m tall (z halved), sampled
/// every 0.01 s, and its vertical gap there.
fn tallest(p: &plan::Plan) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    let mut t = 0.0;
    while t <= p.duration_s {
        let (a, b) = (p.motion(0, t).0, p.motion(1, t).0);
        let d = a - b;
        let s = DVec3::new(d.x, d.y, 0.5 * d.z).length();
        if s < best.0 {
            best = (s, d.z.abs());
        }
        t += 0.01;
    }
    best
}

#[test]
fn the_planner_keeps_the_ellipsoid_of_a_vertical_minimum() {
    let dir = tempfile::tempdir().unwrap();
    // Without it: the sphere holds (the lines pass 3.5 m apart), the ellipsoid does not.
    let round = plan::plan(&show(dir.path(), None)).unwrap();
    let (d, dz) = tallest(&round);
    eprintln!("sphere only: {d:.3} m in the ellipsoid's terms, {dz:.2} m apart in height");
    assert!(d < 2.0, "{d}");
    assert!(round.scenes[1].capt.min_distance_m >= 3.0);
    // With it: every sampled instant keeps the ellipsoid, and so does the plan check.
    let sh = show(dir.path(), Some(6.0));
    let tall = plan::plan(&sh).unwrap();
    let (d, dz) = tallest(&tall);
    // The assignment made where the ellipsoid is a sphere goes the other way: CAPT's lines
    // keep it with no delay (the distance-optimal one's lines pass 1.74 m apart in its
    // terms, and no start delay separates them).
    assert_eq!(
        tall.scenes[1].capt.pairs_at_risk, 0,
        "{:?}",
        tall.scenes[1].collision_free
    );
    eprintln!("min_vertical_m = 6: {d:.3} m, {dz:.2} m apart in height");
    assert!(d >= 3.0 - 1e-6, "{d}");
    let mut rep = swarmlight::show::safety::check_plan(&tall, &sh.limits);
    stacked::check(&sh, &tall, &mut rep);
    let item = rep
        .items
        .iter()
        .find(|i| i.name.starts_with("min distance, 6 m tall"))
        .expect("the ellipsoid's item");
    assert!(item.ok, "{item:?}");
}

/// The shipped `stacked_apart` (two layers 6.5 m apart, `min_vertical_m = 6`): it plans, the
/// takeoff and the landing are staggered to keep the ellipsoid (measured: 16 drones start
/// late on each), and the plan check finds no drone in another's wake and the ellipsoid
/// kept (3.25 m in its terms).
#[test]
fn the_stacked_show_apart_keeps_its_layers_out_of_each_others_wake() {
    let path = common::asset("shows/stacked_apart.toml");
    let sh = Show::from_toml(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
    let p = plan::plan(&sh).unwrap();
    for s in &p.scenes {
        assert_eq!(
            s.capt.pairs_at_risk, 0,
            "{}: {:?}",
            s.name, s.collision_free
        );
    }
    assert!(p.scenes[0]
        .collision_free
        .as_deref()
        .is_some_and(|n| n.contains("start late")));
    let mut rep = swarmlight::show::safety::check_plan(&p, &sh.limits);
    stacked::check(&sh, &p, &mut rep);
    for name in ["time in another's wake", "min distance, 6 m tall"] {
        let item = rep.items.iter().find(|i| i.name.starts_with(name)).unwrap();
        assert!(item.ok, "{item:?}");
    }
}
