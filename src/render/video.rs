//! `preview.mp4` beside `preview.gif`: the frames encoded as H.264 by `ffmpeg` (found on
//! PATH; swarmlight links no codec), yuv420p so every player takes it, written atomically.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The encoder program.
pub const FFMPEG: &str = "ffmpeg";

/// Checks that `ffmpeg` runs and has the H.264 encoder `libx264`, before a run spends
/// its time (`--video` fails fast).
pub fn check_ffmpeg() -> Result<()> {
    let out = Command::new(FFMPEG)
        .args(["-hide_banner", "-encoders"])
        .output()
        .map_err(|e| {
            Error::Tool(format!(
                "--video: cannot run {FFMPEG} ({e}); install it (Debian: apt-get install ffmpeg) or leave out --video (the PNG frames and preview.gif need nothing)"
            ))
        })?;
    if !String::from_utf8_lossy(&out.stdout).contains("libx264") {
        return Err(Error::Tool(format!(
            "--video: this {FFMPEG} has no libx264 H.264 encoder (Debian's ffmpeg has it)"
        )));
    }
    Ok(())
}

/// Encodes `dir/frames/frame_%05d.png` at `fps` into `dir/preview.mp4`; returns its path.
pub fn write_mp4(dir: &Path, fps: f64) -> Result<PathBuf> {
    let path = dir.join("preview.mp4");
    let partial = dir.join(".preview.mp4.partial");
    let out = Command::new(FFMPEG)
        .args(["-hide_banner", "-loglevel", "error", "-y", "-framerate"])
        .arg(format!("{fps}"))
        .arg("-i")
        .arg(dir.join("frames").join("frame_%05d.png"))
        // yuv420p needs even sizes; +faststart puts the index first for web players.
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-crf",
            "20",
            "-movflags",
            "+faststart",
            "-f",
            "mp4",
        ])
        .arg(&partial)
        .output()
        .map_err(|e| Error::Tool(format!("--video: cannot run {FFMPEG}: {e}")))?;
    if !out.status.success() {
        let _ = std::fs::remove_file(&partial);
        return Err(Error::Tool(format!(
            "--video: {FFMPEG} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    std::fs::rename(&partial, &path).map_err(|e| Error::io(&path, e))?;
    Ok(path)
}
