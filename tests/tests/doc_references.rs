//! The documentation's references hold.
//!
//! - Every citation of `docs/physics.md` or `docs/design.md` by section number, in any tracked
//!   `*.rs, *.md, *.js, *.html, *.toml, *.sh` file, names a heading that exists. A bare § (no
//!   file name in front) follows the convention stated at the top of `docs/physics.md`: it
//!   refers to the last of `physics.md` / `design.md` named before it on the same line; on a
//!   line that names neither, to `docs/design.md` inside that file and to `docs/physics.md`
//!   everywhere else; a § directly after a capitalised word (`Numerical Recipes §6.4`) belongs
//!   to an outside work and is not checked.
//! - No file cites the design contract by its old upper-case file names, which are not in the
//!   repository.
//! - The README's verification table names, for every row, tests that exist in `core/tests/`.
//! - The layer tables of `docs/design.md` §1.2 and §1.3 hold for every `crate::` path in
//!   `core/src` and `server/src`: no module uses a module of a higher layer. A file belongs to
//!   its top-level module (`solver/cohesive.rs` to `solver`), and files of one top-level module
//!   may use each other. `super::` paths are not followed; comments are not read.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

const PHYSICS: &str = "docs/physics.md";
const DESIGN: &str = "docs/design.md";
const SECTION: char = '\u{a7}';

/// The checkout to check: this one, or the one `GRAINFRAC_DOC_ROOT` names (to try a rewrite on a
/// copy without building there).
fn repo_root() -> PathBuf {
    if let Some(dir) = std::env::var_os("GRAINFRAC_DOC_ROOT") {
        return PathBuf::from(dir);
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn read(root: &Path, rel: &str) -> String {
    std::fs::read_to_string(root.join(rel)).unwrap_or_else(|e| panic!("cannot read {rel}: {e}"))
}

/// The files to scan, relative to the root: git's tracked files, or a walk of the tree that
/// skips `target/` and hidden folders where git is not available.
fn scanned_files(root: &Path) -> Vec<String> {
    const EXTENSIONS: [&str; 6] = ["rs", "md", "js", "html", "toml", "sh"];
    let wanted = |p: &str| {
        Path::new(p)
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| EXTENSIONS.contains(&e))
    };
    let git = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(["ls-files", "-z"])
        .output();
    let mut files: Vec<String> = match git {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout)
            .split('\0')
            .filter(|p| !p.is_empty() && wanted(p))
            .filter(|p| root.join(p).is_file())
            .map(str::to_string)
            .collect(),
        _ => {
            let mut all = Vec::new();
            walk(root, root, &mut all);
            all.into_iter().filter(|p| wanted(p)).collect()
        }
    };
    files.sort();
    files
}

fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || name == "target" {
            continue;
        }
        if path.is_dir() {
            walk(root, &path, out);
        } else if let Ok(rel) = path.strip_prefix(root) {
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
}

/// Section numbers of a document's headings: `## §4 Cohesive joints` gives "4",
/// `### §7.5 Direct tension` gives "7.5".
fn headings(text: &str) -> BTreeSet<String> {
    text.lines()
        .filter_map(|line| {
            let rest = line.trim_start_matches('#');
            if rest.len() == line.len() {
                return None;
            }
            let rest = rest.trim_start().strip_prefix(SECTION)?;
            let (number, _) = section_number(rest);
            (!number.is_empty()).then_some(number)
        })
        .collect()
}

/// The section number at the start of `s` (`7.5` of `7.5, ...`) and the bytes it took; a
/// trailing dot (`§4.`) is not part of it.
fn section_number(s: &str) -> (String, usize) {
    let mut end = 0;
    let bytes = s.as_bytes();
    let digit = |i: usize| bytes.get(i).is_some_and(u8::is_ascii_digit);
    // Digits, and a dot only between digits.
    while digit(end) || (end > 0 && bytes.get(end) == Some(&b'.') && digit(end + 1)) {
        end += 1;
    }
    (s[..end].to_string(), end)
}

/// One citation: which document and which section.
#[derive(Debug, PartialEq)]
struct Citation {
    doc: &'static str,
    section: String,
}

/// The citations of our two documents on one line of `file`, by the convention above. A
/// range `§4–6` or `§7.1–7.3` gives both ends.
fn citations_in_line(file: &str, line: &str) -> Vec<Citation> {
    let mut named: Vec<(usize, &'static str)> = Vec::new();
    for (needle, doc) in [("physics.md", PHYSICS), ("design.md", DESIGN)] {
        named.extend(line.match_indices(needle).map(|(i, _)| (i, doc)));
    }
    named.sort();
    let default = if file == DESIGN { DESIGN } else { PHYSICS };
    let mut found = Vec::new();
    for (at, _) in line.match_indices(SECTION) {
        let after = &line[at + SECTION.len_utf8()..];
        let (number, used) = section_number(after);
        if number.is_empty() {
            continue;
        }
        let doc = match named.iter().rev().find(|(i, _)| *i < at) {
            Some((_, doc)) => *doc,
            None => {
                let word: String = line[..at]
                    .trim_end()
                    .chars()
                    .rev()
                    .take_while(|c| c.is_alphanumeric())
                    .collect();
                if word.chars().last().is_some_and(char::is_uppercase) {
                    continue; // an outside work's section, e.g. "Numerical Recipes §6.4"
                }
                default
            }
        };
        found.push(Citation {
            doc,
            section: number.clone(),
        });
        let rest = &after[used..];
        let range_end = rest
            .strip_prefix('\u{2013}')
            .or_else(|| rest.strip_prefix('-'))
            .map(|r| section_number(r).0)
            .filter(|n| !n.is_empty());
        if let Some(end) = range_end {
            // "§7.1–3" means §7.1 to §7.3.
            let end = match (number.rsplit_once('.'), end.contains('.')) {
                (Some((parent, _)), false) => format!("{parent}.{end}"),
                _ => end,
            };
            found.push(Citation { doc, section: end });
        }
    }
    found
}

#[test]
fn bare_section_convention() {
    let s = |n: &str| format!("{SECTION}{n}");
    let cite = |doc, section: &str| Citation {
        doc,
        section: section.to_string(),
    };
    assert_eq!(
        citations_in_line("a.rs", &format!("see {PHYSICS} {}, {}", s("5"), s("8"))),
        [cite(PHYSICS, "5"), cite(PHYSICS, "8")]
    );
    assert_eq!(
        citations_in_line("a.rs", &format!("({}) and {DESIGN} {}", s("8"), s("7"))),
        [cite(PHYSICS, "8"), cite(DESIGN, "7")]
    );
    assert_eq!(
        citations_in_line(DESIGN, &format!("as in {}.", s("3.2"))),
        [cite(DESIGN, "3.2")]
    );
    assert_eq!(
        citations_in_line("a.rs", &format!("{PHYSICS} {}\u{2013}6", s("4"))),
        [cite(PHYSICS, "4"), cite(PHYSICS, "6")]
    );
    assert!(citations_in_line("a.rs", &format!("Numerical Recipes {}", s("6.4"))).is_empty());
    assert_eq!(
        citations_in_line("a.rs", &format!("see {}", s("2"))),
        [cite(PHYSICS, "2")]
    );
}

#[test]
fn every_section_citation_resolves_and_no_old_names_remain() {
    let root = repo_root();
    let mut known: BTreeMap<&str, BTreeSet<String>> = BTreeMap::new();
    for doc in [PHYSICS, DESIGN] {
        let h = headings(&read(&root, doc));
        assert!(!h.is_empty(), "{doc} has no numbered headings");
        for number in &h {
            if let Some((parent, _)) = number.rsplit_once('.') {
                assert!(
                    h.contains(parent),
                    "{doc}: heading {SECTION}{number} has no parent {SECTION}{parent}"
                );
            }
        }
        known.insert(doc, h);
    }
    // Spelled in two halves so that this file does not match itself.
    let old_names = [["PHYS", "ICS.md"].concat(), ["SP", "EC.md"].concat()];
    let mut problems = Vec::new();
    let files = scanned_files(&root);
    assert!(files.len() > 50, "found only {} files to scan", files.len());
    for file in &files {
        let Ok(text) = std::fs::read_to_string(root.join(file)) else {
            continue;
        };
        for (n, line) in text.lines().enumerate() {
            for old in &old_names {
                if line.contains(old.as_str()) {
                    problems.push(format!(
                        "{file}:{}: cites {old}, which is not in the repository; cite {PHYSICS} \
                         or {DESIGN} (/work/tools/rewrite_refs.sh rewrites these)",
                        n + 1
                    ));
                }
            }
            for c in citations_in_line(file, line) {
                if !known[c.doc].contains(&c.section) {
                    problems.push(format!(
                        "{file}:{}: {SECTION}{} names no heading of {}",
                        n + 1,
                        c.section,
                        c.doc
                    ));
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "{} dangling documentation references:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn readme_verification_rows_name_existing_tests() {
    let root = repo_root();
    let readme = read(&root, "README.md");
    let mut lines = readme
        .lines()
        .enumerate()
        .skip_while(|(_, l)| !l.starts_with("## Verification"))
        .skip(1)
        .skip_while(|(_, l)| !l.starts_with('|'));
    let (_, header) = lines.next().expect("README has a verification table");
    assert!(
        header.contains("test"),
        "README verification table has no test column: {header}"
    );
    let mut problems = Vec::new();
    let mut rows = 0;
    for (n, line) in lines.skip(1).take_while(|(_, l)| l.starts_with('|')) {
        rows += 1;
        let cell = line.trim_end().trim_end_matches('|');
        let cell = cell.rsplit('|').next().unwrap_or("");
        let mut file: Option<String> = None;
        let mut named = 0;
        for (i, token) in cell.split('`').enumerate() {
            if i % 2 == 0 || token.is_empty() {
                continue;
            }
            if token.ends_with(".rs") {
                file = Some(token.to_string());
                continue;
            }
            let Some(f) = &file else {
                problems.push(format!(
                    "README.md:{}: test `{token}` has no file before it",
                    n + 1
                ));
                continue;
            };
            named += 1;
            // A bare file name is an integration test of the core; a path is from the root.
            let path = if f.contains('/') {
                f.clone()
            } else {
                format!("core/tests/{f}")
            };
            let source = std::fs::read_to_string(root.join(&path)).unwrap_or_default();
            if !source.contains(&format!("fn {token}(")) {
                problems.push(format!("README.md:{}: no `fn {token}` in {path}", n + 1));
            }
        }
        if named == 0 {
            problems.push(format!("README.md:{}: the row names no test", n + 1));
        }
    }
    assert!(rows > 10, "README verification table has only {rows} rows");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Layers of a crate's top-level modules, read from the table under the heading of
/// `docs/design.md` that contains `marker`: rows `| 3 | `mesh` | ... |`, bottom first. Rows
/// whose first cell is not a number (the crate root) are not read.
fn layer_table(design: &str, marker: &str) -> BTreeMap<String, usize> {
    let mut lines = design
        .lines()
        .skip_while(|l| !(l.starts_with('#') && l.contains(marker)))
        .skip(1)
        .skip_while(|l| !l.starts_with('|'));
    let mut layers = BTreeMap::new();
    lines.next(); // header
    for line in lines.take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.split('|').collect();
        let Some(Ok(layer)) = cells.get(1).map(|c| c.trim().parse::<usize>()) else {
            continue;
        };
        let modules = cells.get(2).copied().unwrap_or("");
        for (i, name) in modules.split('`').enumerate() {
            if i % 2 == 1 && !name.is_empty() {
                let previous = layers.insert(name.to_string(), layer);
                assert!(previous.is_none(), "{DESIGN}: `{name}` is in two layers");
            }
        }
    }
    assert!(
        !layers.is_empty(),
        "{DESIGN} has no layer table under a heading with {marker}"
    );
    layers
}

/// The top-level module a source file of `src` belongs to; `None` for the crate root
/// (`lib.rs`, `main.rs`, `bin/`).
fn top_module(rel: &Path) -> Option<String> {
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    if rel.components().count() == 1 {
        let stem = first.strip_suffix(".rs").unwrap_or(&first).to_string();
        return (!["lib", "main"].contains(&stem.as_str())).then_some(stem);
    }
    (first != "bin").then_some(first)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The text with every `//` comment blanked (line structure kept). A `//` inside a string
/// literal blanks the rest of its line too, which can only hide a path, not invent one.
fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn ident_at(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The first path segments used after each `crate::` in `code`, with their byte offsets:
/// `crate::solver::Solver` gives `solver`, `crate::{mesh::X, scene}` gives `mesh` and `scene`.
fn crate_paths(code: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (at, m) in code.match_indices("crate::") {
        let before = code[..at].chars().last();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // some_crate::
        }
        let rest = &code[at + m.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 0;
            let mut start = 0;
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        push_segment(&mut out, at, &group[start..i]);
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        push_segment(&mut out, at, &group[start..i]);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
        } else {
            push_segment(&mut out, at, rest);
        }
    }
    out
}

fn push_segment(out: &mut Vec<(usize, String)>, at: usize, entry: &str) {
    let name = ident_at(entry.trim_start());
    if !name.is_empty() && name != "self" {
        out.push((at, name.to_string()));
    }
}

/// `pub use module::Item;` and `pub use module::{A, B as C};` of a crate root: item → module.
fn root_reexports(lib: &str) -> BTreeMap<String, String> {
    let mut map = BTreeMap::new();
    for line in strip_comments(lib).lines() {
        let Some(path) = line.trim().strip_prefix("pub use ") else {
            continue;
        };
        let path = path.trim_end_matches(';');
        let Some((module, rest)) = path.split_once("::") else {
            continue;
        };
        let items = match rest.rsplit_once("::") {
            Some((_, tail)) => tail,
            None => rest,
        };
        for item in items.trim_matches(|c| c == '{' || c == '}').split(',') {
            let item = item.split(" as ").last().unwrap_or("").trim();
            if !item.is_empty() {
                map.insert(item.to_string(), module.to_string());
            }
        }
    }
    map
}

fn check_layers(
    root: &Path,
    src: &str,
    layers: &BTreeMap<String, usize>,
    problems: &mut Vec<String>,
) {
    let src_dir = root.join(src);
    let reexports = ["lib.rs", "main.rs"]
        .iter()
        .filter_map(|f| std::fs::read_to_string(src_dir.join(f)).ok())
        .map(|t| root_reexports(&t))
        .fold(BTreeMap::new(), |mut all, m| {
            all.extend(m);
            all
        });
    let mut files = Vec::new();
    rust_files(&src_dir, &mut files);
    let modules: BTreeSet<String> = files
        .iter()
        .filter_map(|f| top_module(f.strip_prefix(&src_dir).ok()?))
        .collect();
    let table_ref = if src.starts_with("core") {
        "1.2"
    } else {
        "1.3"
    };
    for file in &files {
        let rel_in_src = file.strip_prefix(&src_dir).expect("file under src");
        let rel = format!("{src}/{}", rel_in_src.to_string_lossy().replace('\\', "/"));
        let Some(module) = top_module(rel_in_src) else {
            continue; // the crate root may use every layer
        };
        let Some(&own) = layers.get(&module) else {
            problems.push(format!(
                "{rel}: module `{module}` is not in the layer table of {DESIGN} {SECTION}{table_ref}"
            ));
            continue;
        };
        let code = strip_comments(&std::fs::read_to_string(file).expect("readable source"));
        for (at, name) in crate_paths(&code) {
            let line = code[..at].matches('\n').count() + 1;
            let target = if modules.contains(&name) || layers.contains_key(&name) {
                Some(name.clone())
            } else {
                reexports.get(&name).cloned()
            };
            let Some(target) = target else {
                problems.push(format!(
                    "{rel}:{line}: `{module}` (layer {own}) uses `crate::{name}`, an item of the \
                     crate root; import it from the module that defines it"
                ));
                continue;
            };
            if target == module {
                continue;
            }
            match layers.get(&target) {
                None => problems.push(format!(
                    "{rel}:{line}: `{module}` uses `{target}`, which is not in the layer table of \
                     {DESIGN} {SECTION}{table_ref}"
                )),
                Some(&theirs) if theirs > own => problems.push(format!(
                    "{rel}:{line}: `{module}` (layer {own}) uses `{target}` (layer {theirs}), a \
                     layer above it ({DESIGN} {SECTION}{table_ref})"
                )),
                Some(_) => {}
            }
        }
    }
}

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let root = repo_root();
    let design = read(&root, DESIGN);
    let mut problems = Vec::new();
    for (src, marker) in [("core/src", "`core/src`"), ("server/src", "`server/src`")] {
        let layers = layer_table(&design, marker);
        check_layers(&root, src, &layers, &mut problems);
    }
    assert!(
        problems.is_empty(),
        "{} layer violations:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn crate_path_parsing() {
    let code = "use crate::{mesh::X, scene};\nfn f() { crate::solver::run(); my_crate::no(); }";
    let names: Vec<String> = crate_paths(code).into_iter().map(|(_, n)| n).collect();
    assert_eq!(names, ["mesh", "scene", "solver"]);
    let re = root_reexports("pub use scene::{Scene, SceneError};\npub use db::Db;\n");
    assert_eq!(re["SceneError"], "scene");
    assert_eq!(re["Db"], "db");
    assert_eq!(
        top_module(Path::new("solver/cohesive.rs")).as_deref(),
        Some("solver")
    );
    assert_eq!(top_module(Path::new("scene.rs")).as_deref(), Some("scene"));
    assert_eq!(top_module(Path::new("lib.rs")), None);
}
