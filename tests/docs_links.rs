//! The README and docs/ link only to what a clone has (issue 19, item 13: card images pointing
//! into ../shared were broken in any clone): every relative link or image target of a Markdown
//! file exists in the repository, and none leaves it.

use std::path::{Path, PathBuf};

/// The targets of `[text](target)` and `![alt](target)` in `text`, with their line numbers.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((n + 1, after[..end].trim().to_string()));
            rest = &after[end..];
        }
    }
    out
}

fn markdown_files(root: &Path) -> Vec<PathBuf> {
    let mut files = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    for dir in ["docs", "scenes", "deploy"] {
        let Ok(rd) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut v: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .collect();
        v.sort();
        files.extend(v);
    }
    files.into_iter().filter(|p| p.exists()).collect()
}

#[test]
fn relative_links_resolve_inside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root_abs = root.canonicalize().unwrap();
    let mut bad = Vec::new();
    let files = markdown_files(root);
    assert!(files.len() >= 5, "found {files:?}");
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for (line, target) in link_targets(&text) {
            // External links, in-page anchors and mail are not files.
            if target.contains("://") || target.starts_with('#') || target.starts_with("mailto:") {
                continue;
            }
            let path = target.split(['#', ' ']).next().unwrap_or_default();
            if path.is_empty() {
                continue;
            }
            let full = file.parent().unwrap().join(path);
            let inside = full
                .canonicalize()
                .map(|p| p.starts_with(&root_abs))
                .unwrap_or(false);
            if !inside {
                bad.push(format!(
                    "{}:{line}: '{target}' is not a file of this repository",
                    file.strip_prefix(root).unwrap_or(&file).display()
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "broken or outside links:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_link_scanner_finds_links_and_images() {
    let t = link_targets("a [x](docs/a.md) b ![i](img/p.png) and [y](https://e.org/z)\n[n](#top)");
    assert_eq!(
        t,
        [
            (1, "docs/a.md".to_string()),
            (1, "img/p.png".to_string()),
            (1, "https://e.org/z".to_string()),
            (2, "#top".to_string())
        ]
    );
}
