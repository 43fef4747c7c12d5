//! PNG pictures of the plots, for places that do not show SVG (chat,
//! issue trackers): the same SVG rasterized by resvg, pure Rust, with the
//! machine's font files for the text (read, not linked: where there are
//! none, the lines are drawn and the text is left out).

use std::sync::OnceLock;

use resvg::{tiny_skia, usvg};

/// The SVG document `svg` as a PNG file's bytes, at its own size.
///
/// # Errors
///
/// An SVG that does not parse, or a picture of no size.
pub fn render(svg: &str) -> Result<Vec<u8>, String> {
    static FONTS: OnceLock<usvg::FontdbResolver> = OnceLock::new();
    let resolvers = usvg::Resolvers {
        font: FONTS.get_or_init(|| usvg::FontdbResolver::new(system_fonts)),
        ..usvg::Resolvers::default()
    };
    let tree = usvg::Tree::from_str(svg, &usvg::Options::default(), &resolvers)
        .map_err(|e| format!("SVG: {e}"))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| format!("a picture of {}×{} pixels", size.width(), size.height()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| format!("PNG: {e}"))
}

/// The machine's fonts, `sans-serif` (the plots' family) set to one it has:
/// the first of a few common faces, else any.
fn system_fonts() -> usvg::fontdb::Database {
    const SANS: [&str; 5] = [
        "DejaVu Sans",
        "Liberation Sans",
        "Noto Sans",
        "FreeSans",
        "Arial",
    ];
    let mut db = usvg::fontdb::Database::new();
    db.load_system_fonts();
    let families: Vec<String> = db
        .faces()
        .flat_map(|face| face.families.iter().map(|(name, _)| name.clone()))
        .collect();
    let chosen = SANS
        .iter()
        .map(ToString::to_string)
        .find(|name| families.contains(name))
        .or_else(|| families.first().cloned());
    if let Some(family) = chosen {
        db.set_sans_serif_family(family);
    }
    db
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_renders_at_its_own_size() {
        let svg = crate::report::Plot::new("t", "x", "y")
            .with(
                "s",
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                crate::report::Style::Line,
            )
            .svg();
        let png = render(&svg).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // The IHDR chunk: width and height, big-endian, after the signature.
        let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(png[20..24].try_into().unwrap());
        assert_eq!((width, height), (800, 400));
    }
}
