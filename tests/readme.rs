//! The README and the user guide stay true: the shot `docs/shot-file.md` shows as a template is
//! the bundled `ranges/examples/EX-HFF-01` shot, line for line, and that shot loads; the fit table
//! on the front page is what the command it names prints.

use std::path::PathBuf;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The fenced block of language `lang` that follows the heading `heading`.
fn block_after(text: &str, heading: &str, lang: &str) -> String {
    let start = text.find(heading).expect("heading on the page");
    let rest = &text[start..];
    let open = format!("```{lang}\n");
    let b = rest.find(&open).expect("fenced block") + open.len();
    let e = rest[b..].find("```").expect("closing fence") + b;
    rest[b..e].to_string()
}

#[test]
fn shot_file_page_matches_the_bundled_shot() {
    let page = std::fs::read_to_string(manifest().join("docs/shot-file.md")).unwrap();
    let heading = "# The shot file: what a shot looks like";
    let toml_shown = block_after(&page, heading, "toml");
    let csv_shown = block_after(&page, heading, "csv");
    let dir = manifest().join("ranges/examples");
    let toml_file = std::fs::read_to_string(dir.join("EX-HFF-01.toml")).unwrap();
    let csv_file = std::fs::read_to_string(dir.join("EX-HFF-01.csv")).unwrap();
    let file_lines: Vec<&str> = toml_file.lines().map(str::trim).collect();
    for line in toml_shown.lines() {
        // The page annotates lines with comments; the content before the comment is the file's.
        let content = line.split('#').next().unwrap().trim();
        if content.is_empty() {
            continue;
        }
        assert!(
            file_lines.contains(&content),
            "docs/shot-file.md shows `{content}`, not in EX-HFF-01.toml"
        );
    }
    for line in csv_shown.lines() {
        assert!(
            csv_file.lines().any(|l| l == line),
            "docs/shot-file.md shows `{line}`, not in EX-HFF-01.csv"
        );
    }
    let shot = rangefit::input::load_shot(&dir.join("EX-HFF-01.toml")).expect("the template loads");
    assert_eq!(shot.id, "EX-HFF-01");
}

/// The fenced block that follows the first line of `text` containing `marker` (any language).
fn plain_block_after(text: &str, marker: &str) -> Vec<String> {
    let start = text.find(marker).expect("marker in README");
    let rest = &text[start..];
    let b = rest.find("```\n").expect("fenced block") + 4;
    let e = rest[b..].find("```").expect("closing fence") + b;
    rest[b..e].lines().map(str::to_string).collect()
}

/// The fit table the README shows is what `rangefit fit` prints for the command it names, line for
/// line up to its `...`, apart from the wall time at the end of the χ² line (which it leaves out).
#[test]
fn readme_fit_table_is_what_the_command_prints() {
    let readme = std::fs::read_to_string(manifest().join("README.md")).unwrap();
    let shown = plain_block_after(&readme, "`rangefit fit` prints a table like this");
    let (shown, ellipsis) = match shown.iter().position(|l| l.trim() == "...") {
        Some(k) => (&shown[..k], true),
        None => (&shown[..], false),
    };
    assert!(
        ellipsis && shown.len() > 10,
        "the README shows a part of the table"
    );
    // The command the README gives, through the library the binary calls.
    let marker = "prints a table like this (REF-CAP-01, `rangefit fit tests/data/reference/REF-CAP-01.toml --config tests/data/ref-cap-01.fit.toml`)";
    assert!(
        readme.contains(marker),
        "the README names the command it shows"
    );
    let shot = rangefit::input::load_shot(&manifest().join("tests/data/reference/REF-CAP-01.toml"))
        .unwrap();
    let (config, _) =
        rangefit::fit::select::load_config(&manifest().join("tests/data/ref-cap-01.fit.toml"))
            .unwrap();
    let fit = rangefit::fit::fit_shot(&shot, &config).unwrap();
    let printed = rangefit::fit::summary::summary_text(&fit);
    let printed: Vec<String> = printed
        .lines()
        .map(|l| {
            // The χ² line ends with the fit's wall time: `;  0.068 s`.
            let l = match (l.contains("χ²_ν"), l.rfind(";  ")) {
                (true, Some(k)) if l.ends_with(" s") => &l[..k],
                _ => l,
            };
            l.trim_end().to_string()
        })
        .collect();
    for (i, line) in shown.iter().enumerate() {
        assert_eq!(
            printed.get(i).map(String::as_str),
            Some(line.trim_end()),
            "README line {} of the fit table differs from the command's output:\n{}",
            i + 1,
            printed.join("\n")
        );
    }
}
