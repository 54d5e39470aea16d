//! Atomic output files: write a temporary file beside the target, then rename over it.
//!
//! An interrupted run therefore never leaves half a `metrics.json` or `telemetry.csv`.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// The folder `path` lies in (created if missing; `.` for a bare name) and its file name,
/// where the temporaries go beside it.
fn parent_and_name(path: &Path) -> Result<(&Path, String)> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    Ok((dir, name))
}

/// Writes `bytes` to `path` atomically (same-directory temporary file, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let (dir, name) = parent_and_name(path)?;
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Writes the files `k < count` as the folder `dir`, atomically as a whole: `file(k, bytes)`
/// fills `bytes` (empty, a buffer each thread reuses) and names the file. They go to a
/// temporary sibling folder (on every core, without a sync per file: thousands of drones'
/// trajectories would spend seconds in fsync), which is synced once and renamed over `dir`;
/// an interrupted export leaves the previous folder whole.
pub fn write_dir_atomic<F>(dir: &Path, count: usize, file: F) -> Result<()>
where
    F: Fn(usize, &mut Vec<u8>) -> String + Sync,
{
    let (parent, name) = parent_and_name(dir)?;
    let pid = std::process::id();
    let tmp = parent.join(format!(".{name}.tmp-{pid}"));
    let old = parent.join(format!(".{name}.old-{pid}"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    let threads = crate::par::cores();
    let failed = std::sync::Mutex::new(None);
    std::thread::scope(|sc| {
        for t in 0..threads {
            let (file, tmp, failed) = (&file, &tmp, &failed);
            sc.spawn(move || {
                let mut bytes = Vec::new();
                for k in (t..count).step_by(threads) {
                    bytes.clear();
                    let p = tmp.join(file(k, &mut bytes));
                    if let Err(e) = std::fs::write(&p, &bytes) {
                        *failed.lock().unwrap_or_else(|e| e.into_inner()) = Some((p, e));
                        return;
                    }
                }
            });
        }
    });
    let done = match failed.into_inner().unwrap_or_else(|e| e.into_inner()) {
        Some((p, e)) => Err(Error::io(&p, e)),
        None => (|| {
            std::fs::File::open(&tmp)?.sync_all()?;
            if dir.exists() {
                std::fs::rename(dir, &old)?;
            }
            std::fs::rename(&tmp, dir)
        })()
        .map_err(|e| Error::io(dir, e)),
    };
    let _ = std::fs::remove_dir_all(&old);
    if done.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    done
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/metrics.json");
        write_atomic(&p, b"{\"a\": 1}").unwrap();
        write_atomic(&p, b"{\"a\": 2}").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"{\"a\": 2}");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap()).unwrap().collect();
        assert_eq!(names.len(), 1, "temporary file left behind");
    }

    #[test]
    fn a_folder_is_replaced_whole() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("tr");
        let files = |n: usize| {
            move |k: usize, b: &mut Vec<u8>| {
                assert!(b.is_empty(), "each file starts from an empty buffer");
                b.resize(k + 1, n as u8);
                format!("f{k}")
            }
        };
        write_dir_atomic(&dir, 5, files(1)).unwrap();
        write_dir_atomic(&dir, 3, files(2)).unwrap();
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["f0", "f1", "f2"], "the old folder's files are gone");
        assert_eq!(std::fs::read(dir.join("f2")).unwrap(), [2, 2, 2]);
        assert_eq!(std::fs::read(dir.join("f0")).unwrap(), [2]);
        assert_eq!(
            std::fs::read_dir(root.path()).unwrap().count(),
            1,
            "no temporaries left"
        );
    }
}
