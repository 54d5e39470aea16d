//! One writer per output folder, as cargo keeps one build per target directory: a command
//! that writes into `DIR` first creates `DIR/.swarmlight.lock` holding its process id and
//! command line, and removes it when done. A second writer refuses, naming the first; a
//! lock whose process is gone (killed, crashed) is stale and taken over.

use crate::error::{Error, Result};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The lock file's name inside an output folder.
pub const LOCK_FILE: &str = ".swarmlight.lock";

/// A held lock on an output folder; dropping it releases the folder.
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
}

impl Drop for OutLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether process `pid` is running (Linux: `/proc/PID`; elsewhere assumed running, so a
/// stale lock there is removed by hand).
fn alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    let stat = Path::new("/proc").join(pid.to_string()).join("stat");
    match std::fs::read_to_string(stat) {
        // A zombie (state Z) has exited: its lock is stale.
        Ok(s) => s
            .rsplit_once(')')
            .is_none_or(|(_, rest)| !rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// Whether the file at `path` was modified less than a second ago.
fn younger_than_a_second(path: &Path) -> bool {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age < std::time::Duration::from_secs(1))
}

/// Takes `dir` (created if missing) for this process, or says who holds it.
pub fn lock_dir(dir: &Path) -> Result<OutLock> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = dir.join(LOCK_FILE);
    let me = std::process::id();
    let command: Vec<String> = std::env::args().collect();
    // Enough 50 ms waits to outlast a second of an empty lock.
    for _ in 0..30 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                let _ = writeln!(f, "{me}\n{}", command.join(" "));
                return Ok(OutLock { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let text = std::fs::read_to_string(&path).unwrap_or_default();
                let mut lines = text.lines();
                let pid: Option<u32> = lines.next().and_then(|l| l.trim().parse().ok());
                let other = lines.next().unwrap_or("").to_string();
                match pid {
                    Some(p) if p != me && alive(p) => {
                        return Err(Error::Busy(format!(
                            "{}: another swarmlight is writing into this folder (pid {p}: `{other}`); wait for it to finish or choose another output folder (a stale lock from a process that is gone is taken over by itself; {} names the holder)",
                            dir.display(),
                            path.display()
                        )))
                    }
                    // Empty: its writer is between creating it and writing its pid (a few
                    // µs); wait for that, unless it has been empty for a second (the
                    // writer died there), then it is stale like the rest: ours (a nested
                    // command), gone, or unreadable.
                    None if text.is_empty() && younger_than_a_second(&path) => {
                        std::thread::sleep(std::time::Duration::from_millis(50))
                    }
                    _ => {
                        let _ = std::fs::remove_file(&path);
                    }
                }
            }
            Err(e) => return Err(Error::io(&path, e)),
        }
    }
    Err(Error::Busy(format!(
        "{}: could not take {} (another writer keeps taking it)",
        dir.display(),
        path.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A held folder refuses a second lock from a live process and is free after the drop;
    /// a lock naming a process that is gone, or left empty, is taken over.
    #[test]
    fn one_writer_and_stale_locks() {
        let dir = tempfile_dir();
        let a = lock_dir(&dir).unwrap();
        // Pretend another live process holds it: pid 1 (init) is always running.
        std::fs::write(dir.join(LOCK_FILE), "1\nswarmlight run x --out d\n").unwrap();
        let e = lock_dir(&dir).unwrap_err().to_string();
        assert!(e.contains("pid 1") && e.contains("swarmlight run x"), "{e}");
        drop(a);
        assert!(!dir.join(LOCK_FILE).exists());
        // A pid beyond any Linux pid_max: gone, so stale.
        std::fs::write(dir.join(LOCK_FILE), "4294967\nswarmlight show y\n").unwrap();
        let b = lock_dir(&dir).unwrap();
        let text = std::fs::read_to_string(dir.join(LOCK_FILE)).unwrap();
        assert!(text.starts_with(&std::process::id().to_string()), "{text}");
        drop(b);
        // An empty lock (its writer died before writing its pid) blocks for a second, then
        // is taken over.
        std::fs::write(dir.join(LOCK_FILE), "").unwrap();
        let t0 = std::time::Instant::now();
        let c = lock_dir(&dir).unwrap();
        assert!(t0.elapsed() >= std::time::Duration::from_millis(900));
        drop(c);
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn tempfile_dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarmlight-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }
}
