//! Docs that cannot drift from the code: the CLI reference is the binary's `--help`; every
//! key of the show and scenario references is one the parsers accept, and every key they
//! accept is documented; every relative link and `#anchor` of the Markdown resolves; every
//! command of the README's and the guide's `sh` blocks that names a shipped file runs (long
//! ones: its file `check`s or `validate`s) and exits as the text says; the architecture's
//! twin table is `TWINS`. `SWARMLIGHT_BLESS=1` writes docs/reference/cli.md from the binary.

mod common;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmlight"))
}

/// The subcommands, in `--help`'s order.
const COMMANDS: [&str; 9] = [
    "run", "check", "adapters", "validate", "show", "compare", "bench", "sweep", "envelope",
];

fn help(cmd: Option<&str>) -> String {
    let mut c = bin();
    if let Some(s) = cmd {
        c.arg(s);
    }
    let out = c.arg("--help").output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

/// docs/reference/cli.md as the binary's help gives it.
fn cli_md() -> String {
    let mut s = String::from(
        "# Reference: the command line\n\nEvery subcommand's `--help`, as the binary prints it (written by\n`SWARMLIGHT_BLESS=1 cargo test --release --test docs`; `tests/docs.rs` fails when this\nfile and the binary part).\n\n## swarmlight\n\n```text\n",
    );
    s += &help(None);
    s += "```\n";
    for c in COMMANDS {
        s += &format!("\n## swarmlight {c}\n\n```text\n{}```\n", help(Some(c)));
    }
    s
}

#[test]
fn the_cli_reference_is_the_binarys_help() {
    let path = root().join("docs/reference/cli.md");
    let want = cli_md();
    if std::env::var_os("SWARMLIGHT_BLESS").is_some() {
        std::fs::write(&path, &want).unwrap();
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    if have != want {
        let first = have
            .lines()
            .zip(want.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(have.lines().count().min(want.lines().count()));
        panic!(
            "docs/reference/cli.md differs from --help from line {} (have {:?}, --help {:?}); run SWARMLIGHT_BLESS=1 cargo test --release --test docs",
            first + 1,
            have.lines().nth(first),
            want.lines().nth(first)
        );
    }
}

/// The keys the parser of `kind` (`validate` for shows, `check` for scenarios) accepts in
/// `section` (`""`: the top level), read from its refusal of an unknown key there.
fn accepted(kind: &str, base: &str, section: &str) -> BTreeSet<String> {
    let dir = tempfile::tempdir().unwrap();
    // The probe goes into the section where the base has it, else into a section of its own.
    let probe = "zz_not_a_key = 1\n";
    let header = if section == "scene" {
        "[[scene]]\n".to_string()
    } else {
        format!("[{section}]\n")
    };
    let text = match section {
        "" => format!("{probe}{base}"),
        _ if base.contains(&header) => base.replacen(&header, &format!("{header}{probe}"), 1),
        _ => format!("{base}\n{header}{probe}"),
    };
    let path = dir.path().join("probe.toml");
    std::fs::write(&path, text).unwrap();
    let out = bin().arg(kind).arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let list = err
        .split("expected one of ")
        .nth(1)
        .or_else(|| err.split("expected ").nth(1))
        .unwrap_or_else(|| panic!("[{section}]: no list of keys in {err:?}"));
    list.lines()
        .next()
        .unwrap()
        .replace(" or ", ", ")
        .split(", ")
        .filter_map(|k| k.trim().strip_prefix('`')?.split('`').next())
        .map(str::to_string)
        .collect()
}

/// The keys of each section in a reference page, from its tables and its `toml` blocks. In
/// the text a section starts at a line that opens with `` `[name]` `` (or `` `[[name]]` ``,
/// or "Top level"), and a key is a backticked name in a table row's first column
/// (`xy_vel_p/i/d` stands for three); in a `toml` block, a `key =` line under its `[name]`
/// header (the top level before the first), and each header is a key of the top level.
fn documented(page: &str) -> BTreeMap<String, BTreeSet<String>> {
    let text = std::fs::read_to_string(root().join(page)).unwrap();
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut section: Option<String> = None;
    let mut block: Option<String> = None;
    for line in text.lines() {
        if line.starts_with("```") {
            block = (line == "```toml").then(String::new);
            continue;
        }
        if let Some(b) = &mut block {
            // A commented `# key = value` line documents an optional key.
            let l = line.trim();
            let l = l
                .strip_prefix("# ")
                .filter(|c| c.split_once(" = ").is_some_and(|(k, _)| !k.contains(' ')))
                .unwrap_or(l);
            if let Some(h) = l.strip_prefix('[') {
                let name = h.trim_start_matches('[').split(']').next().unwrap_or("");
                out.entry(String::new())
                    .or_default()
                    .insert(name.to_string());
                *b = name.to_string();
            } else if let Some((k, _)) = l.split_once('=').filter(|_| !l.starts_with('#')) {
                let k = k.trim();
                if !k.is_empty() && !k.contains(' ') {
                    out.entry(b.clone()).or_default().insert(k.to_string());
                }
            }
            continue;
        }
        if line.starts_with('#') {
            section = None;
        } else if line.starts_with("Top level") {
            section = Some(String::new());
        } else if let Some(rest) = line.strip_prefix("`[") {
            let name = rest.trim_start_matches('[');
            section = name.split(']').next().map(str::to_string);
        } else if let (Some(s), Some(row)) = (&section, line.strip_prefix("| `")) {
            let first = row.split(" |").next().unwrap_or("");
            for k in first.split(", ") {
                let k = k.trim().trim_matches('`');
                if k.starts_with('[') {
                    continue; // a row naming a section, not a key
                }
                // `render.width` under a table of two sections names its own.
                let (sec, k) = k.split_once('.').unwrap_or((s.as_str(), k));
                let keys = match k.strip_suffix("_p/i/d") {
                    Some(stem) => ["p", "i", "d"].map(|x| format!("{stem}_{x}")).to_vec(),
                    None => vec![k.to_string()],
                };
                out.entry(sec.to_string()).or_default().extend(keys);
            }
        }
    }
    out
}

/// Compares each section's accepted keys with its documented ones; returns the mismatches.
fn mismatches(kind: &str, base: &str, pages: &[&str], sections: &[&str]) -> Vec<String> {
    let mut doc: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for p in pages {
        for (s, keys) in documented(p) {
            doc.entry(s).or_default().extend(keys);
        }
    }
    let page = pages.join(", ");
    let mut bad = Vec::new();
    for s in sections {
        let mut have = accepted(kind, base, s);
        let empty = BTreeSet::new();
        let mut written = doc.get(*s).unwrap_or(&empty).clone();
        if s.is_empty() {
            // The top level's tables are the sections, compared one by one.
            let tables = ["site", "lights"];
            for t in sections.iter().chain(&tables) {
                have.remove(*t);
                written.remove(*t);
            }
        }
        for k in have.difference(&written) {
            bad.push(format!("[{s}] {k}: accepted but not in {page}"));
        }
        for k in written.difference(&have) {
            bad.push(format!("[{s}] {k}: in {page} but not accepted"));
        }
    }
    bad
}

/// Where a show's keys are documented: its own page, the world sections', the look's.
const SHOW_PAGES: [&str; 3] = [
    "docs/reference/show.md",
    "docs/reference/world.md",
    "docs/reference/outputs.md",
];

/// Where a scenario's keys are documented.
const SCENARIO_PAGES: [&str; 3] = [
    "docs/reference/scenario.md",
    "docs/reference/world.md",
    "docs/reference/outputs.md",
];

#[test]
fn every_show_key_is_documented_and_every_documented_key_accepted() {
    let base = "name = \"probe\"\n[drones]\ncount = 2\n";
    let sections = [
        "",
        "drones",
        "takeoff",
        "limits",
        "controller",
        "sim",
        "planning",
        "safety",
        "wind",
        "position_error",
        "faults",
        "render",
        "camera",
        "failsafe",
        "timeline",
        "scene",
    ];
    let bad = mismatches("validate", base, &SHOW_PAGES, &sections);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn every_site_key_is_documented_and_every_documented_key_accepted() {
    let base = "name = \"probe\"\n[drones]\ncount = 2\n[[scene]]\nformation = { kind = \"grid\" }\ncenter = [0.0, 0.0, 30.0]\n";
    // The site file's own top level is the show's `[site]`.
    let have = accepted("validate", base, "site");
    let doc = documented("docs/reference/site.md");
    let written = doc.get("").cloned().unwrap_or_default();
    assert_eq!(
        have, written,
        "[site] accepted against docs/reference/site.md"
    );
}

#[test]
fn every_scenario_key_is_documented_and_every_documented_key_accepted() {
    let base = std::fs::read_to_string(root().join("assets/scenarios/hexagon_line.toml")).unwrap();
    let sections = [
        "",
        "sim",
        "vehicle",
        "controller",
        "graph",
        "leader",
        "formation",
        "initial",
        "render",
        "camera",
        "lights",
        "wind",
        "position_error",
        "faults",
        "safety",
    ];
    let bad = mismatches("check", &base, &SCENARIO_PAGES, &sections);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// GitHub's anchor of a heading.
fn slug(h: &str) -> String {
    h.trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == ' ' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(path: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut fence = false;
    for l in std::fs::read_to_string(path).unwrap().lines() {
        if l.starts_with("```") {
            fence = !fence;
            continue;
        }
        if fence || !l.starts_with('#') {
            continue;
        }
        let s = slug(l.trim_start_matches('#'));
        let n = seen.entry(s.clone()).or_insert(0);
        out.insert(if *n == 0 {
            s.clone()
        } else {
            format!("{s}-{n}")
        });
        *n += 1;
    }
    out
}

fn markdown() -> Vec<PathBuf> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    let mut out = vec![root().join("README.md"), root().join("python/README.md")];
    walk(&root().join("docs"), &mut out);
    out
}

#[test]
fn every_relative_link_and_anchor_resolves() {
    let mut bad = Vec::new();
    for f in markdown() {
        let text = std::fs::read_to_string(&f).unwrap();
        for part in text.split("](").skip(1) {
            let target = part.split([')', ' ']).next().unwrap_or("");
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
            let path = if file.is_empty() {
                f.clone()
            } else {
                f.parent().unwrap().join(file)
            };
            if !path.exists() {
                bad.push(format!("{}: {target}: no such file", f.display()));
            } else if !anchor.is_empty()
                && path.extension().is_some_and(|x| x == "md")
                && !anchors(&path).contains(anchor)
            {
                bad.push(format!("{}: {target}: no such heading", f.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// What a command of the docs comes to: the exit code the text promises.
fn expected_exit(file: &str) -> i32 {
    // The shipped refusal (README, "A first show").
    if file.ends_with("demo_100_windy.toml") {
        3
    } else {
        0
    }
}

#[test]
fn the_docs_commands_on_shipped_files_run() {
    let mut ran = 0;
    for page in ["README.md", "docs/guide.md"] {
        let text = std::fs::read_to_string(root().join(page)).unwrap();
        let mut in_sh = false;
        let mut joined = String::new();
        for line in text.lines() {
            if line.starts_with("```") {
                in_sh = line == "```sh";
                continue;
            }
            if !in_sh {
                continue;
            }
            let l = line.split(" #").next().unwrap_or("").trim_end();
            if let Some(head) = l.strip_suffix('\\') {
                joined += head;
                continue;
            }
            let cmd = std::mem::take(&mut joined) + l;
            let words: Vec<&str> = cmd.split_whitespace().collect();
            let args: &[&str] = match words.as_slice() {
                ["swarmlight", rest @ ..] => rest,
                ["cargo", "run", "--release", "--", rest @ ..] => rest,
                _ => continue,
            };
            let Some(file) = args.iter().find(|a| a.starts_with("assets/")) else {
                continue;
            };
            // Long ones: the file's own check; quick ones as written.
            let (sub, run): (&str, Vec<String>) = match args[0] {
                "validate" | "check" => (args[0], args.iter().map(|s| s.to_string()).collect()),
                "run" => ("check", vec!["check".into(), file.to_string()]),
                _ if file.contains("/shows/") => {
                    ("validate", vec!["validate".into(), file.to_string()])
                }
                _ => continue,
            };
            let out = bin().current_dir(root()).args(&run).output().unwrap();
            assert_eq!(
                out.status.code(),
                Some(if sub == "validate" {
                    expected_exit(file)
                } else {
                    0
                }),
                "{page}: `{cmd}` (as `swarmlight {}`): {}",
                run.join(" "),
                String::from_utf8_lossy(&out.stderr)
            );
            ran += 1;
        }
    }
    assert!(ran >= 8, "only {ran} commands found");
}

#[test]
fn the_architectures_twin_table_is_the_twin_map() {
    use swarmlight::sim::gpu::kernels::{Twin, TWINS};
    let text = std::fs::read_to_string(root().join("docs/architecture.md")).unwrap();
    for (name, twin) in TWINS {
        let row = match twin {
            Twin::Cpu(f, func) => format!("| `{name}.wgsl` | `{f}` `{func}` |"),
            Twin::None(why) => format!("| `{name}.wgsl` | none: {why} |"),
        };
        assert!(
            text.contains(&row),
            "docs/architecture.md lacks the row {row}"
        );
    }
}

/// The scenario reference's example, every key written out, is a scenario `check` accepts
/// without a warning (it is not the shipped `hexagon_line`, and says so).
#[test]
fn the_scenario_references_example_passes_check() {
    let text = std::fs::read_to_string(root().join("docs/reference/scenario.md")).unwrap();
    let start = text.find("```toml\n").expect("a toml block") + 8;
    let block = &text[start..start + text[start..].find("```").unwrap()];
    assert!(
        block.starts_with("name = \"every_key\""),
        "{}",
        &block[..40]
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("every_key.toml");
    std::fs::write(&path, block).unwrap();
    let out = bin().arg("check").arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !err.contains("warning"), "{err}");
}

/// The `[limits]` table's defaults are `Limits::DEFAULT`, the one place the parser takes
/// them from.
/// The default column (the third) of `key`'s row in the table that follows `heading` in
/// `doc`, or a panic naming what is missing.
fn default_cell<'a>(doc: &'a str, heading: &str, key: &str) -> &'a str {
    let table = doc
        .split(&format!("\n{heading}"))
        .nth(1)
        .unwrap_or_else(|| panic!("no {heading} table"));
    let row = table
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .find(|l| l.starts_with(&format!("| `{key}` |")))
        .unwrap_or_else(|| panic!("{heading}: no row for {key}"));
    row.split('|').nth(3).unwrap().trim()
}

/// Whether a table's default cell says `value` (a number, a bool, or a string in
/// backticked quotes); `None` for a value the struct leaves to the flight (null).
fn cell_says(cell: &str, value: &serde_json::Value) -> Option<bool> {
    use serde_json::Value;
    Some(match value {
        Value::Null => return None,
        Value::Bool(b) => cell == b.to_string(),
        Value::Number(x) => cell.parse::<f64>().ok() == x.as_f64(),
        Value::String(t) => cell == format!("`\"{t}\"`"),
        _ => false,
    })
}

/// The (key, default) pairs of a table row that lists several keys in one cell (the
/// backticked names before any unit in parentheses, in column `keys`) and their defaults
/// in another (`values`, comma-separated, in the same order).
fn row_pairs(row: &str, keys: usize, values: usize) -> Vec<(&str, &str)> {
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let names: Vec<&str> = cells[keys]
        .split('(')
        .next()
        .unwrap()
        .split('`')
        .skip(1)
        .step_by(2)
        .collect();
    let defaults: Vec<&str> = cells[values].split(", ").collect();
    assert_eq!(names.len(), defaults.len(), "{row}");
    names.into_iter().zip(defaults).collect()
}

/// Every key of a section's defaults (`defaults`, the struct serialized) has a row in the
/// reference's table after `heading`, and each default the struct fixes is the table's.
fn section_table_agrees(doc: &str, heading: &str, defaults: impl serde::Serialize) {
    let serde_json::Value::Object(map) = serde_json::to_value(defaults).unwrap() else {
        panic!("{heading}: the defaults are not a struct");
    };
    assert!(!map.is_empty());
    for (key, value) in &map {
        let cell = default_cell(doc, heading, key);
        if let Some(agrees) = cell_says(cell, value) {
            assert!(
                agrees,
                "{heading} {key}: the table says {cell}, the parser's default is {value}"
            );
        }
    }
}

#[test]
fn the_show_sections_tables_defaults_are_the_parsers() {
    use swarmlight::show::file::{Controller, Limits, Planning, Sim};
    use swarmlight::sim::scenario::filter::Safety;
    let doc = std::fs::read_to_string(root().join("docs/reference/show.md")).unwrap();
    section_table_agrees(&doc, "`[limits]`", Limits::DEFAULT);
    section_table_agrees(&doc, "`[controller]`", Controller::DEFAULT);
    section_table_agrees(&doc, "`[sim]`", Sim::defaults());
    section_table_agrees(&doc, "`[planning]`", Planning::DEFAULT);
    let mut safety = serde_json::to_value(Safety::defaults(true)).unwrap();
    // A show refuses min_distance_m (its row says so); the rest are the filter's.
    safety.as_object_mut().unwrap()["min_distance_m"] = serde_json::Value::Null;
    section_table_agrees(&doc, "`[safety]`", safety);
}

/// The scenario reference's one-row `[safety]` line lists its keys and their defaults in
/// the same order: they are the parser's (a scenario's filter is off by default).
#[test]
fn the_scenario_safety_row_is_the_parsers() {
    let doc = std::fs::read_to_string(root().join("docs/reference/scenario.md")).unwrap();
    let row = doc
        .lines()
        .find(|l| l.starts_with("| `[safety]` |"))
        .expect("a [safety] row");
    let pairs = row_pairs(row, 2, 4);
    let defaults =
        serde_json::to_value(swarmlight::sim::scenario::filter::Safety::defaults(false)).unwrap();
    for &(key, cell) in &pairs {
        let value = &defaults[key];
        // The filter's name is written bare in this row: `none`.
        let cell = match value {
            serde_json::Value::String(_) => format!("`\"{}\"`", cell.trim_matches('`')),
            _ => cell.to_string(),
        };
        assert_eq!(
            cell_says(&cell, value),
            Some(true),
            "{key}: {cell} against {value}"
        );
    }
    assert_eq!(
        pairs.len(),
        defaults.as_object().unwrap().len(),
        "every key listed"
    );
}

/// The scenario reference's `[sim]` rows (a summary table: section, key, type, default)
/// say the parser's defaults.
#[test]
fn the_scenario_sim_rows_are_the_parsers() {
    let doc = std::fs::read_to_string(root().join("docs/reference/scenario.md")).unwrap();
    let rows: Vec<Vec<&str>> = doc
        .lines()
        .skip_while(|l| !l.starts_with("| `[sim]` |"))
        .take_while(|l| l.starts_with("| `[sim]` |") || l.starts_with("| |"))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    let serde_json::Value::Object(defaults) =
        serde_json::to_value(swarmlight::sim::scenario::sections::Sim::defaults()).unwrap()
    else {
        panic!("[sim]'s defaults are not a struct");
    };
    assert_eq!(rows.len(), defaults.len(), "a row per key of [sim]");
    for (key, value) in &defaults {
        let row = rows
            .iter()
            .find(|r| r[2] == format!("`{key}`"))
            .unwrap_or_else(|| panic!("[sim]: no row for {key}"));
        assert_eq!(
            cell_says(row[4], value),
            Some(true),
            "[sim] {key}: the table says {}, the parser {value}",
            row[4]
        );
    }
}

/// The show drone's table in the theory (its keys, defaults and sources) and the show
/// reference's `[drones]` rows of the rotors and the power train say the model's defaults
/// (`Envelope`, `AutopilotGains`, `PowerTrain`, the rotors).
#[test]
fn the_show_drones_tables_are_the_models_defaults() {
    use swarmlight::model::energy::PowerTrain;
    use swarmlight::model::multirotor::{
        AutopilotGains, Envelope, DEFAULT_ROTORS, DEFAULT_ROTOR_D_M,
    };
    let (e, g) = (Envelope::default(), AutopilotGains::default());
    let want: BTreeMap<&str, f64> = [
        ("mass_kg", e.mass_kg),
        ("drag_area_m2", e.drag_area_m2),
        ("size_m", e.size_m),
        ("v_max_h", e.v_max_h),
        ("v_up", e.v_up),
        ("v_down", e.v_down),
        ("tilt_max_deg", e.tilt_max_deg),
        ("thrust_to_weight", e.thrust_to_weight),
        ("thrust_min", e.thrust_min),
        ("tau_s", e.tau_s),
        ("xy_p", g.xy_p),
        ("z_p", g.z_p),
        ("xy_vel_p", g.xy_vel_p),
        ("xy_vel_i", g.xy_vel_i),
        ("xy_vel_d", g.xy_vel_d),
        ("z_vel_p", g.z_vel_p),
        ("z_vel_i", g.z_vel_i),
        ("z_vel_d", g.z_vel_d),
    ]
    .into_iter()
    .collect();
    let theory = std::fs::read_to_string(root().join("docs/theory.md")).unwrap();
    let mut seen = BTreeSet::new();
    for row in theory
        .lines()
        .skip_while(|l| !l.starts_with("| key | default | source |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
    {
        for (key, cell) in row_pairs(row, 1, 2) {
            let value: f64 = cell.parse().unwrap();
            let model = want
                .get(key)
                .unwrap_or_else(|| panic!("{key}: not a drone key"));
            assert_eq!(
                value, *model,
                "{key}: the theory says {value}, the model {model}"
            );
            seen.insert(key);
        }
    }
    assert_eq!(seen.len(), want.len(), "a row for every drone key");
    let p = PowerTrain::default();
    let show = std::fs::read_to_string(root().join("docs/reference/show.md")).unwrap();
    for (key, value) in [
        ("rotors", serde_json::json!(DEFAULT_ROTORS)),
        ("rotor_diameter_m", serde_json::json!(DEFAULT_ROTOR_D_M)),
        ("battery_wh", serde_json::json!(p.battery_wh)),
        ("reserve_pct", serde_json::json!(p.reserve_pct)),
        ("figure_of_merit", serde_json::json!(p.figure_of_merit)),
        ("drive_efficiency", serde_json::json!(p.drive_efficiency)),
        ("avionics_w", serde_json::json!(p.avionics_w)),
    ] {
        let cell = default_cell(&show, "`[drones]`", key);
        assert_eq!(
            cell_says(cell, &value),
            Some(true),
            "drones.{key}: the table says {cell}, the model {value}"
        );
    }
}

/// The show reference's `[render]` rows say the renderer's defaults
/// (`RenderSettings::default`, `look::FPS`).
#[test]
fn the_render_rows_are_the_renderers_defaults() {
    let d = swarmlight::render::RenderSettings::default();
    let want: BTreeMap<&str, f64> = [
        ("render.width", d.width as f64),
        ("render.height", d.height as f64),
        ("render.fps", swarmlight::look::FPS),
        ("render.light_radius_m", d.light_radius_m),
        ("render.intensity", d.intensity),
        ("render.exposure", d.exposure),
    ]
    .into_iter()
    .collect();
    let doc = std::fs::read_to_string(root().join("docs/reference/show.md")).unwrap();
    let mut seen = BTreeSet::new();
    for row in doc.lines().filter(|l| l.starts_with("| `render.")) {
        for (key, cell) in row_pairs(row, 1, 3) {
            if key == "render.ground" {
                assert_eq!(cell, d.ground.to_string(), "render.ground");
            } else {
                let model = want
                    .get(key)
                    .unwrap_or_else(|| panic!("{key}: not a render key"));
                assert_eq!(
                    cell.parse::<f64>().ok(),
                    Some(*model),
                    "{key}: the table says {cell}, the renderer {model}"
                );
            }
            seen.insert(key);
        }
    }
    assert_eq!(seen.len(), want.len() + 1, "a row for every [render] key");
}

/// The `[failsafe]` block of the show reference is the firmware's defaults as the parser
/// holds them.
#[test]
fn the_failsafe_blocks_values_are_the_parsers() {
    use swarmlight::sim::failsafe::Failsafe;
    let doc = std::fs::read_to_string(root().join("docs/reference/show.md")).unwrap();
    let block = doc
        .split("```toml\n[failsafe]")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("a [failsafe] block");
    let table: toml::Table = toml::from_str(block).unwrap();
    let d = Failsafe::DEFAULT;
    let (distance, timeout) = Failsafe::HARD_FENCE;
    let want: [(&str, toml::Value); 9] = [
        ("drift_xy_m", d.drift_xy_m.into()),
        ("drift_z_m", d.drift_z_m.into()),
        ("bubble_xy_m", d.bubble_xy_m.into()),
        ("bubble_z_m", d.bubble_z_m.into()),
        ("bubble_timeout_s", d.bubble_timeout_s.into()),
        ("bubble_action", d.bubble_action.name().into()),
        ("hard_fence", true.into()),
        ("hard_fence_distance_m", distance.into()),
        ("hard_fence_timeout_s", timeout.into()),
    ];
    assert_eq!(table.len(), want.len(), "every key, once");
    for (key, value) in want {
        assert_eq!(table.get(key), Some(&value), "failsafe.{key}");
    }
}
