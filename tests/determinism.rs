//! The CPU backend's parallel path is bit-identical to its serial path, and the same seed
//! gives the same metrics.json (timings aside).

mod common;
use common::{fly, multirotor_lattice, parse, scenario};

fn without_timings(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("drone_steps_per_s");
    o.remove("backend");
    v
}

#[test]
fn parallel_equals_serial_bit_for_bit() {
    // Several chunks (CHUNK = 512) so the parallel path really splits the work.
    for sc in [
        scenario("fixed_wing_1k"),
        parse(&multirotor_lattice(2500, 8.0)).unwrap(),
    ] {
        let a = fly(&sc, false);
        let b = fly(&sc, true);
        assert_eq!(a.records.len(), b.records.len());
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!(x.h_d.to_bits(), y.h_d.to_bits(), "H_d at t = {}", x.t);
            assert_eq!(x.e_max.to_bits(), y.e_max.to_bits());
            assert_eq!(x.e_rms.to_bits(), y.e_rms.to_bits());
            assert_eq!(x.cmd_rate_sq_sum.to_bits(), y.cmd_rate_sq_sum.to_bits());
        }
        let ja = without_timings(serde_json::to_value(&a.metrics).unwrap());
        let jb = without_timings(serde_json::to_value(&b.metrics).unwrap());
        assert_eq!(ja, jb);
    }
}

#[test]
fn same_seed_same_metrics_other_seed_other_metrics() {
    let text = multirotor_lattice(300, 10.0);
    let a = fly(&parse(&text).unwrap(), true).metrics;
    let b = fly(&parse(&text).unwrap(), true).metrics;
    let ja = without_timings(serde_json::to_value(&a).unwrap());
    assert_eq!(ja, without_timings(serde_json::to_value(&b).unwrap()));
    let c = fly(&parse(&text.replace("seed = 5", "seed = 6")).unwrap(), true).metrics;
    assert_ne!(
        a.initial_max_error_m, c.initial_max_error_m,
        "the seed drives the initial deviations"
    );
}
