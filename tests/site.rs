//! The site a show flies over (`--site`, `[site]`): the Orlando case (the show turned 7° off
//! its heading next to an audience area fails the plan check, naming drones and distances;
//! at its heading it passes), the fence, and bad sites refused with file, line and key.

use std::path::{Path, PathBuf};
use swarmlight::show::{open, plan, safety};

fn asset(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(p)
}

/// A copy of the shipped lakeside site with `edit` applied, written to a temporary file.
fn site_with(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(asset("sites/lakeside.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("swarmlight_site_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, edit(text)).unwrap();
    p
}

/// first_show on `site`: the plan report's site items and the messages.
fn checked(site: &Path) -> (Vec<safety::Item>, Vec<String>) {
    let flags = open::WorldFlags {
        site: Some(site.to_path_buf()),
        ..Default::default()
    };
    let sh = open::open(&asset("shows/first_show.toml"), &flags).unwrap();
    let p = plan::plan(&sh).unwrap();
    let mut rep = safety::check_plan(&p, &sh.limits);
    let before = rep.items.len();
    let fits = swarmlight::show::world_checks(&sh, &p, &mut rep);
    (rep.items[before..].to_vec(), fits)
}

fn heading(h: f64) -> PathBuf {
    site_with(&format!("heading_{h}"), |t| {
        t.replace("heading_deg = 0.0 ", &format!("heading_deg = {h:.1} "))
    })
}

/// The lawn's corner is at x = 50 m north, y = 25 m east; it reaches far beyond the show, so
/// a point's distance to it is `hypot(max(50 - x, 0), max(y + 25, 0))` on the site. The
/// plan check, exact on straight moves, must equal the smallest of that over every drone
/// sampled every 10 ms (at most 0.05 m above it: 10 ms at the show's 5 m/s) and never lie
/// above it.
fn sampled_distance(h: f64) -> f64 {
    let flags = open::WorldFlags {
        site: Some(heading(h)),
        ..Default::default()
    };
    let sh = open::open(&asset("shows/first_show.toml"), &flags).unwrap();
    let site = sh.site.clone().unwrap();
    let p = plan::plan(&sh).unwrap();
    let mut best = f64::INFINITY;
    let steps = (p.duration_s / 0.01) as usize;
    for k in 0..=steps {
        let t = k as f64 * 0.01;
        for i in 0..p.n {
            let q = site.to_site(p.motion(i, t).0);
            best = best.min((50.0 - q.x).max(0.0).hypot((q.y + 25.0).max(0.0)));
        }
    }
    best
}

#[test]
fn the_show_turned_seven_degrees_comes_too_near_the_audience() {
    let (items, fits) = checked(&asset("sites/lakeside.toml"));
    let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "inside the site's fence (m)",
            "below the fence's ceiling (m)",
            "distance from the audience (m)"
        ]
    );
    assert!(items.iter().all(|i| i.ok), "{items:?}");
    assert!(fits.is_empty(), "{fits:?}");
    let d0 = items[2].worst;
    let s0 = sampled_distance(0.0);
    assert!(d0 <= s0 + 1e-9 && s0 - d0 < 0.05, "{d0} {s0}");

    let (items, fits) = checked(&heading(7.0));
    let aud = &items[2];
    let s7 = sampled_distance(7.0);
    eprintln!(
        "as drawn {d0:.3} m from the lawn; turned 7°: {:.3} m (drone {:?} at t = {:.2} s; sampled {s7:.3} m); {fits:?}",
        aud.worst, aud.drones, aud.time_s
    );
    assert!(
        !aud.ok && aud.worst <= s7 + 1e-9 && s7 - aud.worst < 0.05,
        "{aud:?} {s7}"
    );
    assert!(items[0].ok, "the fence still holds: {:?}", items[0]);
    let msg = fits
        .iter()
        .find(|f| f.contains("audience distance"))
        .unwrap();
    assert!(
        msg.contains("\"east lawn\"")
            && msg.contains(&format!("drone {} at {:.2} m", aud.drones[0], aud.worst))
            && msg.contains("heading_deg"),
        "{msg}"
    );
    // Turned the other way the wall's north end swings away: it passes.
    let (items, _) = checked(&heading(353.0));
    assert!(items[2].ok, "{:?}", items[2]);
}

/// Moved 10 m east (the lawn with it) the ring's wall runs at y = -10, 18 m inside the
/// fence's east side, and the takeoff grid's east row nearer still: the margin is positive
/// and below 18 m. Moved 50 m, the grid is outside: an error naming the site file's line
/// and key, before anything is planned.
#[test]
fn the_fence_margin_is_measured_and_a_grid_outside_it_is_refused() {
    let s = site_with("east10", |t| {
        t.replace("origin_m = [0.0, 0.0]", "origin_m = [0.0, -10.0]")
            .replace(
                "[50.0, -25.0], [120.0, -25.0]",
                "[50.0, -35.0], [120.0, -35.0]",
            )
    });
    let (items, fits) = checked(&s);
    let fence = &items[0];
    assert!(
        fence.ok && fence.worst > 0.0 && fence.worst < 18.0,
        "{fence:?} {fits:?}"
    );
    assert!(items[2].ok, "{:?}", items[2]);
    let s = site_with("east50", |t| {
        t.replace("origin_m = [0.0, 0.0]", "origin_m = [0.0, -50.0]")
    });
    let flags = open::WorldFlags {
        site: Some(s.clone()),
        ..Default::default()
    };
    let Err(e) = open::open(&asset("shows/first_show.toml"), &flags) else {
        panic!("a takeoff grid outside the fence was accepted");
    };
    let e = e.to_string();
    let line = std::fs::read_to_string(&s)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("polygon = [[-70.0"))
        .unwrap()
        + 1;
    assert!(
        e.contains(&format!("east50.toml:{line}"))
            && e.contains("`fence.polygon`")
            && e.contains("outside the fence"),
        "{e}"
    );
}

/// Bad sites: each names the file, the line and the key, and says what is allowed.
#[test]
fn bad_sites_are_refused_with_file_line_and_key() {
    let cases: [(&str, &str, &str, &str); 4] = [
        (
            "[[-70.0, -28.0], [48.0, -28.0], [48.0, 28.0], [-70.0, 28.0]]",
            "[[-70.0, -28.0], [48.0, 28.0], [48.0, -28.0], [-70.0, 28.0]]",
            "fence.polygon",
            "crosses itself",
        ),
        (
            "[[-70.0, -28.0], [48.0, -28.0], [48.0, 28.0], [-70.0, 28.0]]",
            "[[-70.0, 0.0], [0.0, 0.0], [70.0, 0.0]]",
            "fence.polygon",
            "area",
        ),
        (
            "[[50.0, -25.0], [120.0, -25.0]",
            "[[-10.0, -10.0], [120.0, -10.0]",
            "audience[0].polygon",
            "audience_distance_m",
        ),
        (
            "heading_deg = 0.0 ",
            "heading_deg = -7.0 ",
            "placement.heading_deg",
            "[0, 360)",
        ),
    ];
    for (k, (from, to, key, says)) in cases.iter().enumerate() {
        let s = site_with(&format!("bad{k}"), |t| {
            assert!(t.contains(from), "{from}");
            t.replace(from, to)
        });
        let flags = open::WorldFlags {
            site: Some(s.clone()),
            ..Default::default()
        };
        let e = open::open(&asset("shows/first_show.toml"), &flags)
            .err()
            .unwrap_or_else(|| panic!("{key}: accepted"))
            .to_string();
        let text = std::fs::read_to_string(&s).unwrap();
        let leaf = key.rsplit('.').next().unwrap();
        let leaf = leaf.split('[').next().unwrap();
        let lines: Vec<usize> = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.trim_start().starts_with(leaf))
            .map(|(n, _)| n + 1)
            .collect();
        assert!(
            lines
                .iter()
                .any(|l| e.contains(&format!("bad{k}.toml:{l}:")))
                && e.contains(&format!("`{key}`"))
                && e.contains(says),
            "{key}: {e}"
        );
    }
}

/// A show file's own `[site]` is read like a site file (its keys under `site.`), and the
/// CLI's `validate` exits 3 with the audience item failing when turned.
#[test]
fn a_site_section_in_the_show_file_and_the_cli() {
    let show = std::fs::read_to_string(asset("shows/first_show.toml")).unwrap();
    let site = std::fs::read_to_string(asset("sites/lakeside.toml")).unwrap();
    let mut text = show.clone();
    for l in site.lines() {
        let t = l.trim_start();
        if let Some(r) = t.strip_prefix("[[") {
            text += &format!("[[site.{r}\n");
        } else if let Some(r) = t.strip_prefix('[') {
            text += &format!("[site.{r}\n");
        } else if !t.starts_with('#') && !t.is_empty() && !text.contains("\n[site]\n") {
            text += &format!("\n[site]\n{l}\n");
        } else {
            text += &format!("{l}\n");
        }
    }
    let text = text.replace("heading_deg = 0.0 ", "heading_deg = 7.0 ");
    let dir = std::env::temp_dir().join(format!("swarmlight_site_show_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("turned.toml");
    std::fs::write(&path, &text).unwrap();
    let sh = swarmlight::show::file::Show::from_toml(&text, &asset("shows/turned.toml")).unwrap();
    assert_eq!(sh.site.as_ref().map(|s| s.heading_deg), Some(7.0));
    let bad = text.replace("heading_deg = 7.0 ", "heading_deg = 400.0 ");
    let e = swarmlight::show::file::Show::from_toml(&bad, &asset("shows/turned.toml"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("`site.placement.heading_deg`"), "{e}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .arg("validate")
        .arg(asset("shows/first_show.toml"))
        .arg("--site")
        .arg(heading(7.0))
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{out}");
    assert!(
        out.contains("FAIL distance from the audience (m)") && out.contains("east lawn"),
        "{out}"
    );
}
