//! The layering rules of ARCHITECTURE.md, checked on the sources: the physics libraries do not
//! depend on the protocol (nor on iceoryx2, nor on each other), and inside `protocol` only the
//! transport names iceoryx2. A violation fails here with the file that breaks the rule.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// The dependency names in the `[dependencies]`-like tables of a manifest (a line-based read:
/// the manifests list one dependency per line).
fn dependencies(manifest: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(manifest).expect("manifest");
    let mut in_deps = false;
    let mut deps = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_deps = line.ends_with("dependencies]");
            continue;
        }
        if in_deps && let Some((name, _)) = line.split_once(['=', '.']) {
            let name = name.trim();
            if !name.is_empty() && !name.starts_with('#') {
                deps.push(name.to_string());
            }
        }
    }
    deps
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn physics_libraries_know_nothing_of_the_coupling() {
    for (lib, other) in [("dem-server", "fem"), ("fem-server", "dem")] {
        let manifest = root().join(lib).join("Cargo.toml");
        let deps = dependencies(&manifest);
        assert!(
            !deps.is_empty(),
            "{}: no dependencies read",
            manifest.display()
        );
        for banned in ["protocol", "iceoryx2", other] {
            assert!(
                !deps.iter().any(|d| d == banned),
                "{} depends on {banned}: the physics library must not (ARCHITECTURE.md)",
                manifest.display()
            );
        }
    }
}

/// Neither transport's crate is used outside `protocol/src/transport` (the zenoh check looks for
/// its paths: option names like `--zenoh-connect` may say which transport they configure).
#[test]
fn only_the_transport_names_iceoryx2() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let transport = src.join("transport");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 5, "sources not found under {}", src.display());
    for f in files.iter().filter(|f| !f.starts_with(&transport)) {
        let text = std::fs::read_to_string(f).expect("source");
        for (i, line) in text.lines().enumerate() {
            // Doc comments may say what the transport is; code may not use it.
            let code = line.trim_start();
            if code.starts_with("//") {
                continue;
            }
            for banned in ["iceoryx2", "zenoh::"] {
                assert!(
                    !code.contains(banned),
                    "{}:{}: names {banned} outside protocol/src/transport",
                    f.display(),
                    i + 1
                );
            }
        }
    }
}
