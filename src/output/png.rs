//! PNG copies of a command's SVG figures (`--png`, for e-mail and slides): every `.svg` in a
//! run's staging directory is rendered by resvg (pure Rust) at [`SCALE`] times its size,
//! with the embedded DejaVu Sans as every font family, and written beside it as `.png`
//! before the directory is committed, so the PNGs appear with the SVGs or not at all. The
//! same SVG gives the same PNG bytes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Pixels per SVG unit.
pub const SCALE: f32 = 2.0;

/// The font of the figures (also embedded by the SVG plots).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

static ENABLED: AtomicBool = AtomicBool::new(false);

/// Render PNG copies on every later commit of a run directory (the CLI's `--png`).
pub fn enable() {
    ENABLED.store(true, Ordering::Relaxed);
}

/// Whether [`enable`] was called.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

fn options() -> &'static resvg::usvg::Options<'static> {
    static OPT: OnceLock<resvg::usvg::Options<'static>> = OnceLock::new();
    OPT.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(FONT.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Sans");
        db.set_monospace_family("DejaVu Sans");
        resvg::usvg::Options {
            font_family: "DejaVu Sans".to_string(),
            fontdb: Arc::new(db),
            ..Default::default()
        }
    })
}

/// The PNG bytes of the SVG document `svg`, or why it cannot be rendered.
pub fn render(svg: &str) -> Result<Vec<u8>, String> {
    let tree = resvg::usvg::Tree::from_str(svg, options()).map_err(|e| e.to_string())?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * SCALE).ceil() as u32,
        (size.height() * SCALE).ceil() as u32,
    );
    let mut pixmap = resvg::tiny_skia::Pixmap::new(w.max(1), h.max(1))
        .ok_or_else(|| format!("a {w} x {h} image is too large"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::from_scale(SCALE, SCALE),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().map_err(|e| e.to_string())
}

/// Write `NAME.png` beside every `NAME.svg` in `dir`; returns the files written, or the
/// file that failed and why.
pub fn render_dir(dir: &Path) -> Result<Vec<PathBuf>, (PathBuf, String)> {
    let mut svgs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| (dir.to_path_buf(), e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    svgs.sort();
    let mut out = Vec::new();
    for p in svgs {
        let text = std::fs::read_to_string(&p).map_err(|e| (p.clone(), e.to_string()))?;
        let png = render(&text).map_err(|e| (p.clone(), e))?;
        let q = p.with_extension("png");
        std::fs::write(&q, png).map_err(|e| (q.clone(), e.to_string()))?;
        out.push(q);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_renders_to_the_same_png_with_its_text() {
        let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="40"><rect x="10" y="10" width="20" height="20" fill="#ff0000"/><text x="40" y="28" font-family="sans-serif" font-size="16">Hz</text></svg>"##;
        let a = render(svg).unwrap();
        assert_eq!(a, render(svg).unwrap(), "same SVG, same bytes");
        assert!(a.starts_with(b"\x89PNG"));
        // Without text the image differs: the font was found and drawn.
        let bare = svg.replace(">Hz<", "><");
        assert_ne!(a, render(&bare).unwrap());
        assert!(render("<svg").is_err());
    }
}
