//! The source stays layered: every `use` and every `crate::`/`super::` path in `src/` is read, each
//! module's imports are resolved to the module that defines what they name (through `pub use`
//! re-exports), and two rules are checked.
//!
//! 1. **No circle**, at any level: inside every folder, the graph of its entries (a file, or a
//!    sub-folder taken whole) is acyclic.
//! 2. **Layers**: the top-level modules of the crate and the rooms of `fit/` are given in order below
//!    (lowest first); a module may import its own layer or one below, never one above. The picture in
//!    `docs/layout.md` is this table.
//!
//! The reading is textual (comments, strings and `#[cfg(test)]` items are skipped), which is enough
//! for this crate's code: it names modules by path, never by macro.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The crate's top-level modules, lowest layer first. Modules in one layer may import each other
/// (without a circle); a module imports nothing from a later layer.
const CRATE_LAYERS: &[&[&str]] = &[
    &["numeric", "output"],
    &["physics"],
    &["input"],
    &["simulate"],
    &["fit"],
    &["plan", "analysis", "flight"],
    &["report"],
    &["campaign"],
    &["app"],
    &["cli"],
];

/// The rooms of `src/fit/`, lowest first (see the module doc of `fit`).
const FIT_LAYERS: &[&[&str]] = &[
    &["config", "result"],
    &["core", "start"],
    &["build"],
    &["assess"],
    &["single"],
    &["group"],
    &["studies"],
];

type Module = Vec<String>;

/// A source file and the module it is.
struct Source {
    file: PathBuf,
    module: Module,
    code: String,
    /// Its child modules declared `#[cfg(test)] mod name;` (test code in a file of its own).
    test_children: Vec<String>,
}

/// The names of the child modules a file declares for tests only (`#[cfg(test)] mod name;`).
fn test_children(code: &str) -> Vec<String> {
    let t = tokens(code);
    let attr = ["#", "[", "cfg", "(", "test", ")", "]"].map(String::from);
    let mut out = Vec::new();
    for k in 0..t.len() {
        if t[k..].starts_with(&attr) {
            let mut j = k + attr.len();
            if t.get(j).map(String::as_str) == Some("pub") {
                j += 1;
            }
            if t.get(j).map(String::as_str) == Some("mod")
                && t.get(j + 2).map(String::as_str) == Some(";")
            {
                out.push(t[j + 1].clone());
            }
        }
    }
    out
}

fn src_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn sources(dir: &Path, root: &Path, out: &mut Vec<Source>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            sources(&path, root, out);
            continue;
        }
        if path.extension().and_then(|e| e.to_str()) != Some("rs") {
            continue;
        }
        let rel = path.strip_prefix(root).unwrap();
        let mut module: Module = rel
            .iter()
            .map(|c| c.to_str().unwrap().trim_end_matches(".rs").to_string())
            .collect();
        match module.last().map(String::as_str) {
            Some("mod") | Some("lib") => {
                module.pop();
            }
            Some("main") => continue, // the binary: a client of the library, above every layer
            _ => {}
        }
        let text = std::fs::read_to_string(&path).unwrap();
        out.push(Source {
            file: path,
            test_children: test_children(&strip(&text)),
            module,
            code: without_tests(&strip(&text)),
        });
    }
}

/// The text with comments, string and char literals blanked out (its lines kept: what is left
/// out keeps its line breaks).
fn strip(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let start = i;
        let before = out.len();
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if b[i] == b'r'
            && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#'))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            // Raw string r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(b[i]);
                i += 1;
                continue;
            }
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            j += 1;
            while j < b.len() && !b[j..].starts_with(&close) {
                j += 1;
            }
            i = j + close.len();
            out.extend_from_slice(b"\"\"");
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.extend_from_slice(b"\"\"");
        } else if b[i] == b'\'' && (b.get(i + 2) == Some(&b'\'') || b.get(i + 1) == Some(&b'\\')) {
            // A char literal ('x' or '\n', '\u{..}'); a lifetime has no closing quote.
            let mut j = i + 1;
            if b[j] == b'\\' {
                j += 1;
            }
            while j < b.len() && b[j] != b'\'' {
                j += 1;
            }
            i = j + 1;
            out.extend_from_slice(b"' '");
        } else {
            out.push(b[i]);
            i += 1;
        }
        // The line breaks of what was blanked out (a block comment, a multi-line string).
        let kept = out[before..].iter().filter(|&&c| c == b'\n').count();
        let had = b[start..i.min(b.len())]
            .iter()
            .filter(|&&c| c == b'\n')
            .count();
        out.extend(std::iter::repeat_n(b'\n', had.saturating_sub(kept)));
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The code without its `#[cfg(test)]` items: tests may reach anywhere.
fn without_tests(code: &str) -> String {
    let mut code = code.to_string();
    while let Some(at) = code.find("#[cfg(test)]") {
        let rest = &code[at..];
        let end = match (rest.find('{'), rest.find(';')) {
            (Some(brace), semi) if semi.is_none_or(|s| brace < s) => {
                let mut depth = 0;
                let mut end = brace;
                for (k, c) in rest[brace..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = brace + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (_, Some(semi)) => semi + 1,
            _ => rest.len(),
        };
        code.replace_range(at..at + end, "");
    }
    code
}

/// Tokens: identifiers, `::`, and single punctuation characters.
fn tokens(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let c: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < c.len() {
        if c[i].is_alphanumeric() || c[i] == '_' {
            let s = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(c[s..i].iter().collect());
        } else if c[i] == ':' && c.get(i + 1) == Some(&':') {
            out.push("::".into());
            i += 2;
        } else {
            if !c[i].is_whitespace() {
                out.push(c[i].to_string());
            }
            i += 1;
        }
    }
    out
}

/// The paths named by a `use` tree starting at `t[*i]`, each as its segments.
fn use_tree(t: &[String], i: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
    let mut path = prefix.to_vec();
    loop {
        match t.get(*i).map(String::as_str) {
            Some("{") => {
                *i += 1;
                loop {
                    if t.get(*i).map(String::as_str) == Some("}") {
                        *i += 1;
                        break;
                    }
                    use_tree(t, i, &path, out);
                    if t.get(*i).map(String::as_str) == Some(",") {
                        *i += 1;
                    }
                }
                return;
            }
            Some("*") => {
                *i += 1;
                out.push(path);
                return;
            }
            Some(id) if id != "::" && id != "," && id != "}" && id != ";" => {
                path.push(id.to_string());
                *i += 1;
                if t.get(*i).map(String::as_str) == Some("::") {
                    *i += 1;
                    continue;
                }
                if t.get(*i).map(String::as_str) == Some("as") {
                    *i += 2;
                }
                out.push(path);
                return;
            }
            _ => return,
        }
    }
}

/// What one module names: the paths of its `use` items (and whether each is a `pub use`), and the
/// `crate::`/`super::`/`self::` paths in its code.
fn named_paths(code: &str) -> (Vec<Vec<String>>, Vec<Vec<String>>) {
    let t = tokens(code);
    let mut uses = Vec::new();
    let mut reexports = Vec::new();
    let mut i = 0;
    while i < t.len() {
        if t[i] == "use" && (i == 0 || t[i - 1] != "::") {
            let public = i > 0 && (t[i - 1] == "pub" || t[i - 1] == ")");
            i += 1;
            if t.get(i).map(String::as_str) == Some("::") {
                i += 1;
            }
            let mut got = Vec::new();
            use_tree(&t, &mut i, &[], &mut got);
            if public {
                reexports.extend(got.iter().cloned());
            }
            uses.extend(got);
            continue;
        }
        if matches!(t[i].as_str(), "crate" | "super" | "self")
            && t.get(i + 1).map(String::as_str) == Some("::")
            && (i == 0 || t[i - 1] != "::")
        {
            let mut path = vec![t[i].clone()];
            let mut j = i + 1;
            while t.get(j).map(String::as_str) == Some("::") {
                match t.get(j + 1) {
                    Some(s) if s.chars().all(|c| c.is_alphanumeric() || c == '_') => {
                        path.push(s.clone());
                        j += 2;
                    }
                    _ => break,
                }
            }
            uses.push(path);
            i = j;
            continue;
        }
        i += 1;
    }
    (uses, reexports)
}

/// The crate as modules, their imports resolved.
struct Crate {
    modules: BTreeSet<Module>,
    files: BTreeMap<Module, PathBuf>,
    /// `module → name → module it comes from`, from `pub use`.
    reexports: BTreeMap<Module, BTreeMap<String, Vec<String>>>,
    raw: BTreeMap<Module, Vec<Vec<String>>>,
}

impl Crate {
    fn read() -> Crate {
        let root = src_dir();
        let mut all = Vec::new();
        sources(&root, &root, &mut all);
        // Test code in files of its own may reach anywhere, as `#[cfg(test)]` items do.
        let tests_only: Vec<Module> = all
            .iter()
            .flat_map(|s| {
                s.test_children.iter().map(|c| {
                    let mut m = s.module.clone();
                    m.push(c.clone());
                    m
                })
            })
            .collect();
        all.retain(|s| !tests_only.iter().any(|t| s.module.starts_with(t)));
        let modules: BTreeSet<Module> = all.iter().map(|s| s.module.clone()).collect();
        let mut krate = Crate {
            modules,
            files: BTreeMap::new(),
            reexports: BTreeMap::new(),
            raw: BTreeMap::new(),
        };
        for s in &all {
            let (uses, reexports) = named_paths(&s.code);
            let absolute = |p: &Vec<String>| krate.absolute(&s.module, p);
            let re: BTreeMap<String, Vec<String>> = reexports
                .iter()
                .filter_map(absolute)
                .filter_map(|p| p.last().cloned().map(|n| (n, p)))
                .collect();
            // A `pub use` is a door, not a dependency: what it names is reached through it.
            let raw: Vec<Vec<String>> = uses
                .iter()
                .filter(|u| !reexports.contains(u))
                .filter_map(absolute)
                .collect();
            krate.files.insert(s.module.clone(), s.file.clone());
            krate.reexports.insert(s.module.clone(), re);
            krate.raw.insert(s.module.clone(), raw);
        }
        krate
    }

    /// A path as written in `module`, made absolute from the crate root; `None` for other crates.
    fn absolute(&self, module: &Module, path: &[String]) -> Option<Vec<String>> {
        let first = path.first()?;
        let mut out: Vec<String> = match first.as_str() {
            "crate" => Vec::new(),
            "rangefit" => Vec::new(),
            "self" => module.clone(),
            "super" => {
                let mut m = module.clone();
                let mut k = 0;
                while path.get(k).map(String::as_str) == Some("super") {
                    m.pop();
                    k += 1;
                }
                m.extend(path[k..].iter().cloned());
                return Some(m);
            }
            name => {
                // `use child::…` in a module that has that child (2018 paths).
                let mut child = module.clone();
                child.push(name.to_string());
                if self.modules.contains(&child) {
                    module.clone()
                } else {
                    return None;
                }
            }
        };
        let skip = usize::from(matches!(first.as_str(), "crate" | "rangefit" | "self"));
        out.extend(path[skip..].iter().cloned());
        Some(out)
    }

    /// The module that defines what an absolute path names: its longest module prefix, followed
    /// through that module's `pub use` re-exports.
    fn resolve(&self, path: &[String], depth: usize) -> Module {
        let mut m: Module = Vec::new();
        let mut k = 0;
        while k < path.len() {
            let mut next = m.clone();
            next.push(path[k].clone());
            if !self.modules.contains(&next) {
                break;
            }
            m = next;
            k += 1;
        }
        if k < path.len() && depth < 8 {
            if let Some(target) = self.reexports.get(&m).and_then(|r| r.get(&path[k])) {
                if target.as_slice() != path {
                    return self.resolve(target, depth + 1);
                }
            }
        }
        m
    }

    /// Every module's imports, resolved, without itself.
    fn edges(&self) -> BTreeMap<Module, BTreeSet<Module>> {
        self.raw
            .iter()
            .map(|(m, paths)| {
                let to: BTreeSet<Module> = paths
                    .iter()
                    .map(|p| self.resolve(p, 0))
                    .filter(|t| t != m)
                    .collect();
                (m.clone(), to)
            })
            .collect()
    }
}

/// The entry of folder `folder` that holds `module` (its next path segment), `None` outside it.
/// The folder's own `mod.rs` is the entry `"mod"`.
fn entry_in(folder: &[String], module: &Module) -> Option<String> {
    if !module.starts_with(folder) {
        return None;
    }
    Some(
        module
            .get(folder.len())
            .cloned()
            .unwrap_or_else(|| "mod".to_string()),
    )
}

/// The edges between the entries of `folder` (its `mod.rs` included, as `"mod"`), each with one
/// import that makes it.
fn folder_graph(
    edges: &BTreeMap<Module, BTreeSet<Module>>,
    folder: &[String],
) -> BTreeMap<(String, String), (Module, Module)> {
    let mut out = BTreeMap::new();
    for (from, tos) in edges {
        let Some(a) = entry_in(folder, from) else {
            continue;
        };
        for to in tos {
            let Some(b) = entry_in(folder, to) else {
                continue;
            };
            if a != b {
                out.entry((a.clone(), b))
                    .or_insert_with(|| (from.clone(), to.clone()));
            }
        }
    }
    out
}

/// A circle in a graph, if there is one.
fn find_cycle(edges: &BTreeMap<(String, String), (Module, Module)>) -> Option<Vec<String>> {
    let mut adj: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in edges.keys() {
        adj.entry(a).or_default().push(b);
    }
    fn visit<'a>(
        n: &'a str,
        adj: &BTreeMap<&'a str, Vec<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
    ) -> Option<Vec<String>> {
        state.insert(n, 1);
        stack.push(n);
        for &m in adj.get(n).map(Vec::as_slice).unwrap_or(&[]) {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|&s| s == m).unwrap();
                    let mut c: Vec<String> = stack[at..].iter().map(|s| s.to_string()).collect();
                    c.push(m.to_string());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, adj, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n, 2);
        None
    }
    let mut state = BTreeMap::new();
    for &n in adj.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, &adj, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

fn show(m: &Module) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

/// Every folder of the crate (as a module path), the root included.
fn folders(krate: &Crate) -> Vec<Module> {
    let mut out: BTreeSet<Module> = BTreeSet::new();
    for m in &krate.modules {
        let file = &krate.files[m];
        if file
            .file_name()
            .and_then(|f| f.to_str())
            .is_some_and(|f| f == "mod.rs" || f == "lib.rs")
        {
            out.insert(m.clone());
        }
    }
    out.into_iter().collect()
}

#[test]
fn no_import_circle_in_any_folder() {
    let krate = Crate::read();
    let edges = krate.edges();
    let mut circles = Vec::new();
    for folder in folders(&krate) {
        let graph = folder_graph(&edges, &folder);
        if let Some(cycle) = find_cycle(&graph) {
            let witnesses: Vec<String> = cycle
                .windows(2)
                .map(|w| {
                    let (from, to) = &graph[&(w[0].clone(), w[1].clone())];
                    format!("{} → {}", show(from), show(to))
                })
                .collect();
            circles.push(format!(
                "in {}: {} ({})",
                show(&folder),
                cycle.join(" → "),
                witnesses.join("; ")
            ));
        }
    }
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        circles.join("\n")
    );
}

/// The layer of `entry` in `layers`, if listed.
fn layer_of(layers: &[&[&str]], entry: &str) -> Option<usize> {
    layers.iter().position(|l| l.contains(&entry))
}

/// The imports of `folder` that go up its `layers`, and the entries the table does not list.
fn upward_imports(
    edges: &BTreeMap<Module, BTreeSet<Module>>,
    krate: &Crate,
    folder: &[String],
    layers: &[&[&str]],
) -> Vec<String> {
    let mut bad = Vec::new();
    for m in &krate.modules {
        if let Some(e) = entry_in(folder, m) {
            if e != "mod" && layer_of(layers, &e).is_none() {
                bad.push(format!(
                    "{} is in no layer of {}",
                    show(m),
                    show(&folder.to_vec())
                ));
            }
        }
    }
    for ((a, b), (from, to)) in folder_graph(edges, folder) {
        if let (Some(la), Some(lb)) = (layer_of(layers, &a), layer_of(layers, &b)) {
            if lb > la {
                bad.push(format!(
                    "{} imports {} (a layer above it)",
                    show(&from),
                    show(&to)
                ));
            }
        }
    }
    bad.sort();
    bad.dedup();
    bad
}

#[test]
fn every_module_imports_only_its_layer_or_below() {
    let krate = Crate::read();
    let edges = krate.edges();
    let mut bad = upward_imports(&edges, &krate, &[], CRATE_LAYERS);
    bad.extend(upward_imports(
        &edges,
        &krate,
        &["fit".to_string()],
        FIT_LAYERS,
    ));
    assert!(bad.is_empty(), "layering broken:\n{}", bad.join("\n"));
}

/// The `rangefit::cli` paths a front end's code names (comments and strings aside): each a rule
/// of the command line borrowed instead of the use case in `app`.
fn cli_paths(code: &str) -> Vec<String> {
    let code = strip(code);
    // `use` trees (groups such as `rangefit::{cli::x, …}` included) …
    let (uses, _) = named_paths(&code);
    let mut out: Vec<String> = uses
        .into_iter()
        .filter(|p| p.len() > 1 && p[0] == "rangefit" && p[1] == "cli")
        .map(|p| p.join("::"))
        .collect();
    // … and paths written in code.
    let flat: String = code.split_whitespace().collect();
    for (i, _) in flat.match_indices("rangefit::cli::") {
        let rest = &flat[i..];
        let end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(rest.len());
        let p = rest[..end].trim_end_matches(':').to_string();
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// The Python package and the benchmarks are front ends beside the command line: they call the
/// use cases in `app`, never `cli` (issue 37). The detector is checked on a deliberate import.
#[test]
fn front_ends_do_not_name_the_cli() {
    assert_eq!(
        cli_paths(
            "use rangefit::cli::flight::load_case;
// rangefit::cli::x
fn f() { rangefit::cli::plan::run(); }
"
        ),
        [
            "rangefit::cli::flight::load_case",
            "rangefit::cli::plan::run"
        ]
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut bad = vec![];
    for dir in ["python/src", "benches"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "rs"))
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{dir}: no Rust files");
        for f in files {
            for p in cli_paths(&std::fs::read_to_string(&f).unwrap()) {
                bad.push(format!("{}: {p}", f.display()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "front ends naming the CLI:\n{}",
        bad.join("\n")
    );
}

/// The reader itself: a `use` tree with groups, renames and globs, a `super::` path in code, and
/// paths inside comments, strings and test modules that must not count.
#[test]
fn the_reader_sees_what_a_module_names() {
    let code = strip(
        "use super::{a::{B, C as D}, e};\n// use crate::hidden;\nfn f() { let s = \"crate::str\"; \
         crate::g::h(); }\npub use self::k::*;\n#[cfg(test)]\nmod tests { use crate::t; }\n",
    );
    let (uses, reexports) = named_paths(&without_tests(&code));
    let show_all = |v: &[Vec<String>]| v.iter().map(|p| p.join("::")).collect::<Vec<_>>();
    assert_eq!(
        show_all(&uses),
        [
            "super::a::B",
            "super::a::C",
            "super::e",
            "crate::g::h",
            "self::k"
        ]
    );
    assert_eq!(show_all(&reexports), ["self::k"]);
    assert_eq!(
        test_children(&strip(
            "#[cfg(test)]\nmod tests;\nmod real;\n#[cfg(test)]\nmod inline {}\n"
        )),
        ["tests"]
    );
}

/// The longest a function of `fit/` may be, in lines: a function longer than this does several
/// things, and each wants a name (issue 21).
const FIT_FUNCTION_LINES_MAX: usize = 120;

/// Every function of `src/fit/` and its length in lines (from its `fn` line to its closing brace).
fn fit_functions() -> Vec<(String, usize)> {
    functions_of(Some("fit"))
}

/// Every function of `src/` (of the top-level module `top` when given) and its length in lines.
fn functions_of(top: Option<&str>) -> Vec<(String, usize)> {
    let root = src_dir();
    let mut all = Vec::new();
    sources(&root, &root, &mut all);
    let mut out = Vec::new();
    for s in all
        .iter()
        .filter(|s| top.is_none_or(|t| s.module.first().is_some_and(|m| m == t)))
    {
        let code = strip(&std::fs::read_to_string(&s.file).unwrap());
        let lines: Vec<&str> = code.lines().collect();
        for (k, line) in lines.iter().enumerate() {
            let t = tokens(line);
            let Some(f) = t.iter().position(|w| w == "fn") else {
                continue;
            };
            let Some(name) = t
                .get(f + 1)
                .filter(|n| n.starts_with(|c: char| c.is_alphabetic() || c == '_'))
            else {
                continue;
            };
            let mut depth = 0i64;
            let mut opened = false;
            for (j, l) in lines.iter().enumerate().skip(k) {
                for c in l.chars() {
                    match c {
                        '{' => {
                            depth += 1;
                            opened = true;
                        }
                        '}' => depth -= 1,
                        ';' if !opened && depth == 0 => break,
                        _ => {}
                    }
                }
                if opened && depth <= 0 {
                    out.push((format!("{}::{name}", show(&s.module)), j - k + 1));
                    break;
                }
                if !opened && l.trim_end().ends_with(';') {
                    break;
                }
            }
        }
    }
    out
}

#[test]
fn no_function_of_fit_is_longer_than_the_limit() {
    let long: Vec<String> = fit_functions()
        .into_iter()
        .filter(|(_, n)| *n > FIT_FUNCTION_LINES_MAX)
        .map(|(f, n)| format!("{f}: {n} lines"))
        .collect();
    assert!(
        long.is_empty(),
        "longer than {FIT_FUNCTION_LINES_MAX} lines:\n{}",
        long.join("\n")
    );
}

/// The functions of `src/` still longer than [`FIT_FUNCTION_LINES_MAX`] (issue 37 asks for none):
/// the campaign scheduler, whose task closure shares the run's locks. The list may only shrink:
/// a function on it that is short now fails the test until it is taken off.
const LONG_FUNCTIONS_LEFT: &[&str] = &["campaign::run::run_campaign"];

#[test]
fn no_function_of_src_is_longer_than_the_limit() {
    let all = functions_of(None);
    let long: Vec<String> = all
        .iter()
        .filter(|(f, n)| *n > FIT_FUNCTION_LINES_MAX && !LONG_FUNCTIONS_LEFT.contains(&f.as_str()))
        .map(|(f, n)| format!("{f}: {n} lines"))
        .collect();
    assert!(
        long.is_empty(),
        "longer than {FIT_FUNCTION_LINES_MAX} lines:\n{}",
        long.join("\n")
    );
    for f in LONG_FUNCTIONS_LEFT {
        let n = all.iter().find(|(g, _)| g == f).map_or(0, |(_, n)| *n);
        assert!(
            n > FIT_FUNCTION_LINES_MAX,
            "{f} is {n} lines now: take it off LONG_FUNCTIONS_LEFT"
        );
    }
}
