//! The README stays true: the shot it shows as a template under "Inputs" is the bundled
//! `ranges/examples/EX-HFF-01` shot, line for line, and that shot loads.

use std::path::PathBuf;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The fenced block of language `lang` that follows the heading `heading`.
fn block_after(text: &str, heading: &str, lang: &str) -> String {
    let start = text.find(heading).expect("heading in README");
    let rest = &text[start..];
    let open = format!("```{lang}\n");
    let b = rest.find(&open).expect("fenced block") + open.len();
    let e = rest[b..].find("```").expect("closing fence") + b;
    rest[b..e].to_string()
}

#[test]
fn readme_inputs_match_the_bundled_shot() {
    let readme = std::fs::read_to_string(manifest().join("README.md")).unwrap();
    let heading = "## Inputs: what a shot looks like";
    let toml_shown = block_after(&readme, heading, "toml");
    let csv_shown = block_after(&readme, heading, "csv");
    let dir = manifest().join("ranges/examples");
    let toml_file = std::fs::read_to_string(dir.join("EX-HFF-01.toml")).unwrap();
    let csv_file = std::fs::read_to_string(dir.join("EX-HFF-01.csv")).unwrap();
    let file_lines: Vec<&str> = toml_file.lines().map(str::trim).collect();
    for line in toml_shown.lines() {
        // The README annotates lines with comments; the content before the comment is the file's.
        let content = line.split('#').next().unwrap().trim();
        if content.is_empty() {
            continue;
        }
        assert!(
            file_lines.contains(&content),
            "README shows `{content}`, not in EX-HFF-01.toml"
        );
    }
    for line in csv_shown.lines() {
        assert!(
            csv_file.lines().any(|l| l == line),
            "README shows `{line}`, not in EX-HFF-01.csv"
        );
    }
    let shot = rangefit::input::load_shot(&dir.join("EX-HFF-01.toml")).expect("the template loads");
    assert_eq!(shot.id, "EX-HFF-01");
}
