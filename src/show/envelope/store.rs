//! The envelope's cells on disk, so that it resumes after a kill and runs on a cluster:
//! `DIR/envelope_run.json` says what is flown (the show, its world, the grid, the site
//! picture and a fingerprint of all that defines the cells), and `DIR/cells/` holds one file
//! per cell flown (`from_045.0_at_003.00.json`), written atomically when the cell ends. A
//! task finds the cells an earlier run or another task left and flies only the rest;
//! `envelope --collect DIR` assembles the envelope from the cells alone.

use super::plot::SitePicture;
use super::walk::walk_direction;
use super::{Direction, Envelope};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The run file's name.
pub const RUN_FILE: &str = "envelope_run.json";

/// What one cell's flights found.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CellRecord {
    /// Where the wind came from, degrees clockwise from north.
    pub from_deg: f64,
    /// The mean wind at the reference height, m/s.
    pub speed_mps: f64,
    /// Seeds flown (the cell stops at its first failing seed).
    pub flown: usize,
    /// What failed (None: every seed flown holds).
    pub what: Option<String>,
    /// Where drones fell, site coordinates, m.
    pub impacts_m: Vec<[f64; 2]>,
    /// Wall time of its flights, s.
    pub wall_s: f64,
}

/// What an envelope flies, as every task writes it (identically) into `envelope_run.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunInfo {
    /// The show's name.
    pub show: String,
    /// The site's name, when one was given.
    pub site: Option<String>,
    /// Height the speeds are measured at, m.
    pub measured_at_m: Option<f64>,
    /// The world apart from the mean wind, in words.
    pub world: String,
    /// Seeds a cell flies at most.
    pub seeds: usize,
    /// Every direction of the grid (all tasks'), degrees.
    pub from_deg: Vec<f64>,
    /// Every speed, m/s.
    pub speeds_mps: Vec<f64>,
    /// The drone's own wind limit at the reference height, m/s.
    pub drone_limit_mps: f64,
    /// The site picture, when the show has a site.
    pub picture: Option<SitePicture>,
    /// FNV-1a of the show's text, the world flags, the first seed and the grid: cells of
    /// another envelope are never mixed in.
    pub fingerprint: String,
}

/// 64-bit FNV-1a of `bytes`, as hex (stable across builds, unlike std's hasher).
pub fn fingerprint(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The cells folder of one envelope.
pub struct Store {
    dir: PathBuf,
}

impl Store {
    /// The store in `dir` for `info`: writes the run file, or checks that the one there is
    /// the same envelope's (else refuses, naming both).
    pub fn open(dir: &Path, info: &RunInfo) -> Result<Store> {
        let cells = dir.join("cells");
        std::fs::create_dir_all(&cells).map_err(|e| Error::io(&cells, e))?;
        let path = dir.join(RUN_FILE);
        if path.exists() {
            let old = read_info(&path)?;
            if old.fingerprint != info.fingerprint {
                return Err(Error::Invalid {
                    path,
                    line: None,
                    key: "fingerprint".into(),
                    message: format!(
                        "= {:?}: this folder holds the cells of another envelope (of {:?}, {} seeds, {} directions x {} speeds; this one is {:?}, fingerprint {:?}); give a new --out or remove the folder",
                        old.fingerprint,
                        old.show,
                        old.seeds,
                        old.from_deg.len(),
                        old.speeds_mps.len(),
                        info.show,
                        info.fingerprint
                    ),
                });
            }
        } else {
            let json = serde_json::to_vec_pretty(info)?;
            crate::io::write_atomic(&path, &json)?;
        }
        Ok(Store {
            dir: dir.to_path_buf(),
        })
    }

    /// The file of the cell from `from_deg` at `speed`.
    fn file(&self, from_deg: f64, speed: f64) -> PathBuf {
        self.dir
            .join("cells")
            .join(format!("from_{from_deg:05.1}_at_{speed:06.2}.json"))
    }

    /// The cell's record, when a run left it.
    pub fn stored(&self, from_deg: f64, speed: f64) -> Result<Option<CellRecord>> {
        let path = self.file(from_deg, speed);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::io(&path, e)),
        };
        let r: CellRecord = serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.clone(),
            line: Some(e.line()),
            message: format!("not a cell record ({e}); remove it to fly the cell again"),
        })?;
        if (r.from_deg - from_deg).abs() > 1e-6 || (r.speed_mps - speed).abs() > 1e-6 {
            return Err(Error::Invalid {
                path,
                line: None,
                key: "from_deg".into(),
                message: format!(
                    "= {}, speed_mps = {}: the file is named for {from_deg}° at {speed} m/s; remove it",
                    r.from_deg, r.speed_mps
                ),
            });
        }
        Ok(Some(r))
    }

    /// Writes a cell's record atomically.
    pub fn save(&self, r: &CellRecord) -> Result<()> {
        let json = serde_json::to_vec_pretty(r)?;
        crate::io::write_atomic(&self.file(r.from_deg, r.speed_mps), &json)
    }
}

fn read_info(path: &Path) -> Result<RunInfo> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        line: Some(e.line()),
        message: format!("not an envelope run file: {e}"),
    })
}

/// The envelope of `info` from its directions.
pub fn assemble(
    info: &RunInfo,
    directions: Vec<Direction>,
    flights: usize,
    wall_s: f64,
) -> Envelope {
    Envelope {
        show: info.show.clone(),
        site: info.site.clone(),
        measured_at_m: info.measured_at_m,
        world: info.world.clone(),
        seeds: info.seeds,
        drone_limit_mps: info.drone_limit_mps,
        directions,
        flights,
        full_grid_flights: info.from_deg.len() * info.speeds_mps.len() * info.seeds,
        wall_s,
    }
}

/// `envelope --collect DIR`: the envelope of the cells in `dir` (its wall time is the sum of
/// the cells' flight times, over every task). Refuses, naming them, while cells a direction
/// needs are not flown yet.
pub fn collect(dir: &Path) -> Result<(Envelope, Option<SitePicture>)> {
    let info = read_info(&dir.join(RUN_FILE))?;
    let store = Store {
        dir: dir.to_path_buf(),
    };
    let (mut dirs, mut flights, mut wall, mut missing) = (Vec::new(), 0, 0.0, Vec::new());
    for &from in &info.from_deg {
        let (d, n) = walk_direction(from, &info.speeds_mps, &mut |speed| {
            if let Some(r) = store.stored(from, speed)? {
                wall += r.wall_s;
                return Ok(r);
            }
            missing.push(format!("from {from:.0}° at {speed:.1} m/s"));
            // Ends the direction here: what lies beyond depends on this cell.
            Ok(CellRecord {
                from_deg: from,
                speed_mps: speed,
                flown: 0,
                what: Some("not flown yet".into()),
                impacts_m: Vec::new(),
                wall_s: 0.0,
            })
        })?;
        flights += n;
        dirs.push(d);
    }
    if !missing.is_empty() {
        return Err(Error::Invalid {
            path: dir.join("cells"),
            line: None,
            key: "cells".into(),
            message: format!(
                "lack {} cell(s) the envelope needs, not flown yet (the first: {}); run (or re-submit) the tasks of those directions, then collect again",
                missing.len(),
                missing[0]
            ),
        });
    }
    Ok((assemble(&info, dirs, flights, wall), info.picture))
}
