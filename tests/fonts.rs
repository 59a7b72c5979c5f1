//! Figures carry their own fonts: on a machine with no font that fontconfig can find, `rangefit fit
//! --report` still writes every PNG and the PDF, and the PNG text is drawn (the title strip of each
//! figure holds dark glyph pixels). The fonts are the DejaVu files embedded from `assets/fonts/`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Decode a PNG into (width, height, 8-bit RGB or RGBA samples, channels).
fn decode(path: &Path) -> (u32, u32, Vec<u8>, usize) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight, "{}", path.display());
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("{}: unexpected colour type {other:?}", path.display()),
    };
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf, channels)
}

/// Pixels darker than `INK_LUMA` in the rectangle `[x0, x1) × [y0, y1)`.
fn dark_pixels(img: &(u32, u32, Vec<u8>, usize), x0: u32, x1: u32, y0: u32, y1: u32) -> usize {
    /// Glyphs are drawn in black (`style::INK`); anti-aliased edges are grey. 100 of 255 counts the
    /// cores of glyph strokes and nothing of the white paper or the light-grey grid (214 and up).
    const INK_LUMA: u32 = 100;
    let (w, h, buf, ch) = img;
    let mut n = 0;
    for y in y0..y1.min(*h) {
        for x in x0..x1.min(*w) {
            let i = (y as usize * *w as usize + x as usize) * ch;
            let luma = (299 * u32::from(buf[i])
                + 587 * u32::from(buf[i + 1])
                + 114 * u32::from(buf[i + 2]))
                / 1000;
            if luma < INK_LUMA {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn figures_have_text_without_system_fonts() {
    let dir = tempfile::tempdir().unwrap();
    // A fontconfig file that names no font directory: fontconfig (were it used) finds no font at all.
    let conf = dir.path().join("fonts.conf");
    std::fs::write(
        &conf,
        "<?xml version=\"1.0\"?>\n<!DOCTYPE fontconfig SYSTEM \"fonts.dtd\">\n<fontconfig></fontconfig>\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .arg("fit")
        .arg(manifest().join("tests/data/reference/REF-CAP-01.toml"))
        .arg("--config")
        .arg(manifest().join("tests/data/ref-cap-01.fit.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--report")
        .env("FONTCONFIG_FILE", &conf)
        .env_remove("FONTCONFIG_PATH")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("REF-CAP-01-report.pdf").is_file());
    let mut pngs: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    pngs.sort();
    assert_eq!(pngs.len(), 8, "{pngs:?}");
    for p in &pngs {
        let img = decode(p);
        // The figure title is drawn at the top left (bold, 26 px): a 40 px strip, 400 px wide.
        // A title of ~30 characters leaves well over a thousand dark pixels; an empty strip has none.
        /// Fewest dark pixels that count as a drawn title (a single 26 px bold capital has ~150).
        const MIN_TITLE_INK: usize = 500;
        let n = dark_pixels(&img, 0, 400, 0, 40);
        assert!(
            n >= MIN_TITLE_INK,
            "{}: {n} dark pixels in the title strip",
            p.display()
        );
    }
}
