//! Crafted `.skyc` files stay cheap: a zip bomb, 200,000 drones, a show that ends at 1e12 s
//! and a `$ref` cycle are each refused with a message naming the key, before the work they
//! would cost. The bound is on the process's peak resident memory (VmHWM, reset before each
//! case through /proc/self/clear_refs), a count, not a timing.

use std::path::{Path, PathBuf};

/// The peak resident memory of this process since the last reset, MB (Linux).
fn peak_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// Resets the peak to the present resident size (Linux >= 4.0); false where it cannot.
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Writes one entry's bytes.
type Entry<'a> = (&'a str, &'a dyn Fn(&mut dyn std::io::Write));

/// A `.skyc` at `path` holding `entries` (name, writer of its bytes), deflated.
fn skyc(path: &Path, entries: &[Entry]) {
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(true);
    for (name, write) in entries {
        z.start_file(*name, opts).unwrap();
        write(&mut z);
    }
    z.finish().unwrap();
}

fn one_drone(points: &str) -> String {
    format!(
        r#"{{"version": 1, "settings": {{}}, "swarm": {{"drones": [{{"type": "generic", "settings": {{"trajectory": {{"version": 1, "points": {points}}}}}}}]}}}}"#
    )
}

/// Opens `path` as `swarmlight validate PATH` does; returns the error's text and the peak
/// memory it took, MB.
fn refused(path: &Path) -> (String, Option<f64>) {
    let reset = reset_peak();
    let r = swarmlight::show::open::open(path, &Default::default());
    let peak = if reset { peak_mb() } else { None };
    match r {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => (e.to_string(), peak),
    }
}

#[test]
fn crafted_skyc_files_are_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let at = |n: &str| -> PathBuf { dir.path().join(n) };
    let mut peaks = Vec::new();

    // 1. A zip bomb: show.json deflates 256 MiB of spaces into ~250 KB (~1000x).
    let bomb = at("bomb.skyc");
    skyc(
        &bomb,
        &[("show.json", &|w| {
            let chunk = vec![b' '; 1 << 20];
            for _ in 0..256 {
                w.write_all(&chunk).unwrap();
            }
        })],
    );
    let (msg, peak) = refused(&bomb);
    assert!(
        msg.contains("zip bomb") && msg.contains("show.json"),
        "{msg}"
    );
    peaks.push(("zip bomb", peak));

    // 2. 200,000 drones (a 34 MB show.json): refused before the document is built.
    let many = at("many.skyc");
    skyc(
        &many,
        &[("show.json", &|w| {
            w.write_all(br#"{"version": 1, "settings": {}, "swarm": {"drones": ["#)
                .unwrap();
            for i in 0..200_000 {
                let sep = if i == 0 { "" } else { "," };
                write!(
                w,
                r#"{sep}{{"type":"generic","settings":{{"trajectory":{{"version":1,"points":[[0,[{i},0,0],[]],[10,[{i},0,5],[]]]}}}}}}"#
            )
            .unwrap();
            }
            w.write_all(b"]}}").unwrap();
        })],
    );
    let (msg, peak) = refused(&many);
    assert!(
        msg.contains("swarm.drones") && msg.contains("200000 drones") && msg.contains("100000"),
        "{msg}"
    );
    peaks.push(("200,000 drones", peak));

    // 3. A last point at 1e12 s: refused before sampling.
    let long = at("long.skyc");
    let text = one_drone("[[0, [0, 0, 0], []], [1e12, [0, 0, 10], []]]");
    skyc(
        &long,
        &[("show.json", &|w| w.write_all(text.as_bytes()).unwrap())],
    );
    let (msg, peak) = refused(&long);
    assert!(
        msg.contains("swarm.drones[0].settings.trajectory") && msg.contains("before sampling"),
        "{msg}"
    );
    peaks.push(("1e12 s", peak));

    // 4. A $ref cycle: named once, by its references.
    let cycle = at("cycle.skyc");
    let text = r#"{"version": 1, "swarm": {"$ref": "./swarm.json"}}"#;
    let swarm = r#"{"drones": [{"settings": {"trajectory": {"$ref": "./swarm.json#/drones/0/settings"}}}]}"#;
    skyc(
        &cycle,
        &[
            ("show.json", &|w| w.write_all(text.as_bytes()).unwrap()),
            ("swarm.json", &|w| w.write_all(swarm.as_bytes()).unwrap()),
        ],
    );
    let (msg, _) = refused(&cycle);
    assert!(msg.contains("leads back to itself"), "{msg}");
    assert!(
        msg.matches("trajectory").count() <= 2,
        "the path is named once: {msg}"
    );

    for (case, peak) in &peaks {
        eprintln!("{case}: peak {peak:?} MB");
        // The crafted files as the old reader took them: 2.1 GB (a 2 GiB bomb; this one's
        // 256 MiB inflated whole), 4.3 GB, 3.1 GB. Refused first, each stays within a few
        // tens of MB (measured 5, 28 and 5 MB).
        if let Some(p) = peak {
            assert!(*p < 100.0, "{case}: peak {p:.0} MB");
        }
    }
}
