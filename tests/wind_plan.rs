//! The planner knows the wind: the shipped windy show, planned for its 8.5 m/s, asks no
//! drone for more tilt than it has; the same show planned as if the air were calm does
//! (its upwind legs need more airspeed than the drone holds), and a wind the drone cannot
//! hold station in is refused naming the file, line and key.

mod common;
use swarmlight::show::{file::Show, plan, safety, wind_fit};

fn tilt_item(sh: &Show, p: &plan::Plan) -> (safety::Item, Vec<String>) {
    let mut rep = safety::check_plan(p, &sh.limits);
    let msgs = wind_fit::check(sh, p, &mut rep);
    let item = rep
        .items
        .iter()
        .find(|i| i.name.starts_with("tilt in this wind"))
        .expect("a windy show's plan report has the tilt item")
        .clone();
    (item, msgs)
}

#[test]
fn a_plan_for_the_wind_stays_within_the_tilt_and_a_calm_plan_does_not() {
    let sh = Show::from_file(common::asset("shows/windy_night.toml")).unwrap();
    let w = sh.wind_plan.expect("windy_night has a wind");
    let windy = plan::plan(&sh).unwrap();
    let (item, msgs) = tilt_item(&sh, &windy);
    println!(
        "planned for the wind: {:.1}° (limit {}), usable airspeed {:.2} m/s, {:.1} s of show",
        item.worst, item.limit, w.airspeed_mps, windy.duration_s
    );
    assert!(item.ok && msgs.is_empty(), "{item:?} {msgs:?}");
    // The same choreography planned for calm air, flown in the wind: more tilt than 45°
    // somewhere (measured 50.5° at t = 102 s), and the message says where and what to do.
    let mut calm = sh.clone();
    calm.wind_plan = None;
    let still = plan::plan(&calm).unwrap();
    let (item, msgs) = tilt_item(&sh, &still);
    println!(
        "planned for calm air: {:.1}° at t = {:.1} s, {:.1} s of show",
        item.worst, item.time_s, still.duration_s
    );
    assert!(!item.ok && item.worst > 45.0, "{item:?}");
    assert!(msgs[0].contains("transition_s"), "{msgs:?}");
    // Planning for the wind costs time, not shape: the windy plan is the longer one.
    assert!(windy.duration_s > still.duration_s);
}

#[test]
fn a_wind_the_drone_cannot_hold_is_refused_with_its_line() {
    let text = std::fs::read_to_string(common::asset("shows/windy_night.toml"))
        .unwrap()
        .replace("mean_mps = [8.0, 3.0, 0.0]", "mean_mps = [16.0, 0.0, 0.0]");
    let path = common::asset("shows/windy_night.toml");
    let err = Show::from_toml(&text, &path).unwrap_err().to_string();
    assert!(
        err.contains("wind.mean_mps") && err.contains("cannot hold station"),
        "{err}"
    );
    let line = text
        .lines()
        .position(|l| l.starts_with("mean_mps"))
        .unwrap()
        + 1;
    assert!(err.contains(&format!(":{line}:")), "{err}");
}

#[test]
fn an_automatic_transition_is_stretched_until_its_accelerations_fit_the_tilt() {
    // The windy demo's landing, capped in speed alone, needed 46.1° while accelerating
    // (measured); stretched, it needs at most the drone's 45°.
    let sh = Show::from_file(common::asset("shows/demo_100_windy.toml")).unwrap();
    let p = plan::plan(&sh).unwrap();
    let (item, msgs) = tilt_item(&sh, &p);
    println!("windy demo: {:.2}° at t = {:.1} s", item.worst, item.time_s);
    assert!(item.ok && msgs.is_empty(), "{item:?} {msgs:?}");
}
