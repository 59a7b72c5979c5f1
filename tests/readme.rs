//! The front page and the user guide stay true: the shot template on `docs/shot-file.md` is the
//! bundled `ranges/examples/EX-HFF-01` shot, line for line, and that shot loads; the fit table on
//! the front page is what the command it names prints; the front page states the test command and
//! the main job that `.ci/run` runs; every command's page shows its `--help` as the binary prints
//! it; and every relative link in `README.md` and `docs/*.md` points at a file (and a heading) that
//! exists.

use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(manifest().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The fenced block of language `lang` that follows the heading `heading`.
fn block_after(text: &str, heading: &str, lang: &str) -> String {
    let start = text
        .find(heading)
        .unwrap_or_else(|| panic!("heading `{heading}` on the page"));
    let rest = &text[start..];
    let open = format!("```{lang}\n");
    let b = rest.find(&open).expect("fenced block") + open.len();
    let e = rest[b..].find("```").expect("closing fence") + b;
    rest[b..e].to_string()
}

/// The shot file page (`docs/shot-file.md`) shows the bundled EX-HFF-01 shot as a template.
#[test]
fn shot_file_page_matches_the_bundled_shot() {
    let page = read("docs/shot-file.md");
    let heading = "# The shot file: what a shot looks like";
    let toml_shown = block_after(&page, heading, "toml");
    let csv_shown = block_after(&page, heading, "csv");
    let dir = manifest().join("ranges/examples");
    let toml_file = std::fs::read_to_string(dir.join("EX-HFF-01.toml")).unwrap();
    let csv_file = std::fs::read_to_string(dir.join("EX-HFF-01.csv")).unwrap();
    let file_lines: Vec<&str> = toml_file.lines().map(str::trim).collect();
    let mut shown = 0;
    for line in toml_shown.lines() {
        // The page annotates lines with comments; the content before the comment is the file's.
        let content = line.split('#').next().unwrap().trim();
        if content.is_empty() {
            continue;
        }
        shown += 1;
        assert!(
            file_lines.contains(&content),
            "docs/shot-file.md shows `{content}`, not in EX-HFF-01.toml"
        );
    }
    assert!(shown > 5, "docs/shot-file.md shows the shot file");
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
    let start = text
        .find(marker)
        .unwrap_or_else(|| panic!("marker `{marker}` on the page"));
    let rest = &text[start..];
    let b = rest.find("```").expect("fenced block");
    let b = b + rest[b..].find('\n').expect("fence line") + 1;
    let e = rest[b..].find("```").expect("closing fence") + b;
    rest[b..e].lines().map(str::to_string).collect()
}

/// The fit table the front page shows is what `rangefit fit` prints for the command it names, line
/// for line up to its `...`, apart from the wall time at the end of the χ² line (which it leaves out).
#[test]
fn readme_fit_table_is_what_the_command_prints() {
    let readme = read("README.md");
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
    let (config, _) = rangefit::fit::studies::select::load_config(
        &manifest().join("tests/data/ref-cap-01.fit.toml"),
    )
    .unwrap();
    let fit = rangefit::fit::fit_shot(&shot, &config).unwrap();
    let printed = rangefit::fit::result::summary::summary_text(&fit);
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

/// The one line of `.ci/run` that starts with `prefix`.
fn ci_line(ci: &str, prefix: &str) -> String {
    let lines: Vec<&str> = ci
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with(prefix))
        .collect();
    assert_eq!(lines.len(), 1, "one `{prefix}…` line in .ci/run: {lines:?}");
    lines[0].to_string()
}

/// The front page's "On a fresh machine" gives the two commands `.ci/run` runs: the test command,
/// exactly, and the main job, exactly up to its output folder (CI writes into a scratch folder).
#[test]
fn front_page_states_the_commands_ci_runs() {
    let ci = read(".ci/run");
    let test_command = ci_line(&ci, "cargo test");
    let main_job = ci_line(&ci, "cargo run --release -- campaign ");
    let (main_job, _) = main_job
        .split_once(" --out ")
        .expect("the main job in .ci/run names its output folder");

    let readme = read("README.md");
    let shown = block_after(&readme, "## On a fresh machine", "sh");
    let commands: Vec<&str> = shown
        .lines()
        .map(|l| l.split('#').next().unwrap().trim())
        .filter(|l| !l.is_empty())
        .collect();
    assert!(
        commands.contains(&test_command.as_str()),
        "the README's fresh-machine block does not give the test command .ci/run runs, \
         `{test_command}`: {commands:?}"
    );
    assert!(
        commands.iter().any(|c| c
            .split_once(" --out ")
            .is_some_and(|(job, _)| job == main_job)),
        "the README's fresh-machine block does not give the main job .ci/run runs, \
         `{main_job} --out …`: {commands:?}"
    );
}

fn rangefit(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args(args)
        .current_dir(manifest())
        .env_remove("RANGEFIT_RANGES")
        .output()
        .expect("the binary runs");
    assert!(
        o.status.success(),
        "rangefit {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// Lines without trailing blanks and without the blank lines at the end.
fn lines_trimmed(text: &str) -> Vec<String> {
    let mut v: Vec<String> = text.lines().map(|l| l.trim_end().to_string()).collect();
    while v.last().is_some_and(String::is_empty) {
        v.pop();
    }
    v
}

fn guide_pages() -> Vec<PathBuf> {
    let mut pages: Vec<PathBuf> = std::fs::read_dir(manifest().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    pages
}

/// Every subcommand `rangefit --help` lists has one page in `docs/` that shows its `--help` as the
/// binary prints it, and the guide's index names it.
#[test]
fn every_command_page_shows_its_help() {
    let top = rangefit(&["--help"]);
    let commands: Vec<String> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    assert!(
        commands.len() >= 7,
        "the subcommands of `rangefit --help`: {commands:?}"
    );
    let index = read("docs/README.md");
    let pages: Vec<(PathBuf, String)> = guide_pages()
        .into_iter()
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect();
    for cmd in &commands {
        assert!(
            index.contains(&format!("`rangefit {cmd}")),
            "docs/README.md does not name `rangefit {cmd}`"
        );
        let marker = format!("`rangefit {cmd} --help` prints:");
        let on: Vec<&(PathBuf, String)> =
            pages.iter().filter(|(_, t)| t.contains(&marker)).collect();
        assert_eq!(
            on.len(),
            1,
            "one page of docs/ shows `rangefit {cmd} --help`: {:?}",
            on.iter().map(|(p, _)| p).collect::<Vec<_>>()
        );
        let (page, text) = on[0];
        let shown = plain_block_after(text, &marker).join("\n");
        let printed = rangefit(&[cmd, "--help"]);
        assert_eq!(
            lines_trimmed(&shown),
            lines_trimmed(&printed),
            "{} shows another `rangefit {cmd} --help` than the binary prints:\n{printed}",
            page.display()
        );
    }
}

/// `docs/check.md` shows what `rangefit check` prints for the bundled template shot.
#[test]
fn check_page_shows_what_check_prints() {
    let page = read("docs/check.md");
    let shown = plain_block_after(
        &page,
        "`rangefit check ranges/examples/EX-HFF-01.toml` prints",
    );
    let printed = rangefit(&["check", "ranges/examples/EX-HFF-01.toml"]);
    assert_eq!(
        lines_trimmed(&shown.join("\n")),
        lines_trimmed(&printed),
        "docs/check.md differs from what the command prints:\n{printed}"
    );
}

/// The text of `page` outside fenced blocks, without inline code spans.
fn prose(page: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in page.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Drop `code` spans (a link's text may be code: [`x`](x) keeps its target).
        let mut kept = String::new();
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            } else if !in_code {
                kept.push(c);
            }
        }
        out.push(kept);
    }
    out
}

/// GitHub's anchors of the headings of `page`: lower case, spaces to `-`, punctuation dropped,
/// repeated headings numbered `-1`, `-2`, ….
fn anchors(page: &str) -> Vec<String> {
    let mut bases: Vec<String> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    let mut fenced = false;
    for line in page.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let text = line.trim_start_matches('#').trim();
        let slug: String = text
            .to_lowercase()
            .chars()
            .filter_map(|c| match c {
                ' ' => Some('-'),
                '-' | '_' => Some(c),
                c if c.is_alphanumeric() => Some(c),
                _ => None,
            })
            .collect();
        let n = bases.iter().filter(|s| **s == slug).count();
        seen.push(if n == 0 {
            slug.clone()
        } else {
            format!("{slug}-{n}")
        });
        bases.push(slug);
    }
    seen
}

/// The targets of the markdown links and images in `page`, outside code.
fn link_targets(page: &str) -> Vec<String> {
    let mut targets = Vec::new();
    for line in prose(page) {
        let mut rest = line.as_str();
        while let Some(k) = rest.find("](") {
            let after = &rest[k + 2..];
            let end = after.find([')', ' ']).unwrap_or(after.len());
            targets.push(after[..end].to_string());
            rest = &after[end..];
        }
    }
    targets
}

/// Every relative link and image in `README.md` and `docs/*.md` points at a file or folder that
/// exists, and a `#anchor` at a heading of the page it names.
#[test]
fn every_relative_link_resolves() {
    let mut pages = vec![manifest().join("README.md")];
    pages.extend(guide_pages());
    let mut checked = 0;
    let mut broken = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        let dir = page.parent().unwrap();
        for target in link_targets(&text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target.as_str(), None),
            };
            let file: PathBuf = if path.is_empty() {
                page.clone()
            } else {
                dir.join(path)
            };
            let name = format!("{}: ({target})", rel(page));
            if !file.exists() {
                broken.push(format!("{name}: no {}", file.display()));
                continue;
            }
            if let Some(anchor) = anchor {
                let heads = if file.extension().is_some_and(|x| x == "md") {
                    anchors(&std::fs::read_to_string(&file).unwrap())
                } else {
                    Vec::new()
                };
                if !heads.iter().any(|h| h == anchor) {
                    broken.push(format!("{name}: no heading #{anchor} (there: {heads:?})"));
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    assert!(checked > 40, "only {checked} relative links found");
}

fn rel(p: &Path) -> String {
    p.strip_prefix(manifest())
        .unwrap_or(p)
        .display()
        .to_string()
}
