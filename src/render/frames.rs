//! Frame sequences: PNG encoding on a writer thread (the GPU never waits on it), frames
//! written atomically as `frames/frame_00000.png`, and an animated `preview.gif`.

use crate::error::{Error, Result};
use crate::io::write_atomic;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// Widest side of the GIF preview, px.
pub const PREVIEW_MAX_SIDE: u32 = 480;
/// Most frames in the GIF preview (evenly subsampled beyond that).
pub const PREVIEW_MAX_FRAMES: usize = 150;

struct Job {
    index: usize,
    rgba: Vec<u8>,
}

/// Writes frames on its own thread.
pub struct FrameWriter {
    tx: Option<mpsc::SyncSender<Job>>,
    handle: Option<JoinHandle<Result<usize>>>,
}

fn encode_png(rgba: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new_with_quality(
            &mut out,
            image::codecs::png::CompressionType::Fast,
            image::codecs::png::FilterType::Adaptive,
        ),
        rgba,
        w,
        h,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| Error::Backend(format!("PNG encoding: {e}")))?;
    Ok(out)
}

fn downscale(rgba: &[u8], w: u32, h: u32) -> image::RgbaImage {
    let img = image::RgbaImage::from_raw(w, h, rgba.to_vec()).expect("frame size");
    let s = (PREVIEW_MAX_SIDE as f64 / w.max(h) as f64).min(1.0);
    let (pw, ph) = (
        ((w as f64 * s).round() as u32).max(1),
        ((h as f64 * s).round() as u32).max(1),
    );
    image::imageops::resize(&img, pw, ph, image::imageops::FilterType::Triangle)
}

impl FrameWriter {
    /// Starts a writer for `w × h` frames into `dir/frames/` (and `dir/preview.gif` at
    /// `fps` when `gif`), expecting about `expected` frames.
    pub fn start(dir: &Path, w: u32, h: u32, fps: f64, expected: usize, gif: bool) -> Result<Self> {
        let frames_dir = dir.join("frames");
        std::fs::create_dir_all(&frames_dir).map_err(|e| Error::io(&frames_dir, e))?;
        // Frames of an earlier, longer run would otherwise mix with this one's.
        let stale = std::fs::read_dir(&frames_dir).map_err(|e| Error::io(&frames_dir, e))?;
        for entry in stale.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with("frame_") && name.ends_with(".png") {
                std::fs::remove_file(entry.path()).map_err(|e| Error::io(entry.path(), e))?;
            }
        }
        let (tx, rx) = mpsc::sync_channel::<Job>(4);
        let gif_path: Option<PathBuf> = gif.then(|| dir.join("preview.gif"));
        let stride = expected.div_ceil(PREVIEW_MAX_FRAMES).max(1);
        let handle = std::thread::spawn(move || -> Result<usize> {
            let mut preview = Vec::new();
            let mut count = 0;
            for job in rx {
                let png = encode_png(&job.rgba, w, h)?;
                write_atomic(
                    &frames_dir.join(format!("frame_{:05}.png", job.index)),
                    &png,
                )?;
                if gif_path.is_some() && job.index % stride == 0 {
                    preview.push(downscale(&job.rgba, w, h));
                }
                count += 1;
            }
            if let Some(path) = gif_path {
                let mut bytes = Vec::new();
                {
                    let mut enc = image::codecs::gif::GifEncoder::new_with_speed(&mut bytes, 10);
                    enc.set_repeat(image::codecs::gif::Repeat::Infinite)
                        .map_err(|e| Error::Backend(format!("GIF: {e}")))?;
                    let delay = image::Delay::from_numer_denom_ms(
                        (1000.0 * stride as f64 / fps).round() as u32,
                        1,
                    );
                    for img in preview {
                        enc.encode_frame(image::Frame::from_parts(img, 0, 0, delay))
                            .map_err(|e| Error::Backend(format!("GIF: {e}")))?;
                    }
                }
                write_atomic(&path, &bytes)?;
            }
            Ok(count)
        });
        Ok(Self {
            tx: Some(tx),
            handle: Some(handle),
        })
    }

    /// Queues frame `index` (RGBA8, row 0 at the top); blocks only when 4 frames wait.
    pub fn push(&mut self, index: usize, rgba: Vec<u8>) -> Result<()> {
        let tx = self
            .tx
            .as_ref()
            .ok_or_else(|| Error::Backend("frame writer closed".into()))?;
        if tx.send(Job { index, rgba }).is_err() {
            // The writer stopped on an error: finish() reports it.
            return self.finish().map(|_| ());
        }
        Ok(())
    }

    /// Waits for every frame (and the GIF) to be written; returns the frame count.
    pub fn finish(&mut self) -> Result<usize> {
        self.tx.take();
        match self.handle.take() {
            Some(h) => h
                .join()
                .map_err(|_| Error::Backend("frame writer panicked".into()))?,
            None => Err(Error::Backend("frame writer already finished".into())),
        }
    }
}
