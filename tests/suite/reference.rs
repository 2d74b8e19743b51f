//! The command line's reference in docs/ (`cli.md`, `man/*.1`) is what this build generates
//! from its clap definition: a command or flag changed without its reference fails here.

use std::path::PathBuf;

#[test]
fn the_committed_cli_reference_and_man_pages_are_what_this_build_generates() {
    let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs");
    let again = "write it again with `cargo run --release -- reference`";
    let files = acrl::reference::files();
    for (path, generated) in &files {
        let committed = std::fs::read(docs.join(path)).unwrap_or_default();
        assert!(committed == *generated, "docs/{} is not this build's: {again}", path.display());
    }
    // No page of a command that is gone.
    let mut pages: Vec<String> = std::fs::read_dir(docs.join("man"))
        .unwrap()
        .flatten()
        .map(|e| format!("man/{}", e.file_name().to_string_lossy()))
        .collect();
    pages.sort();
    let mut wanted: Vec<String> =
        files.iter().map(|(p, _)| p.display().to_string()).filter(|p| p.starts_with("man/")).collect();
    wanted.sort();
    assert_eq!(pages, wanted, "{again}");
    // What a reader looks for is there: every visible command, and the run's flags.
    let md = String::from_utf8(files[0].1.clone()).unwrap();
    for needle in ["## `acrl run`", "## `acrl study`", "--mode", "--reward", "--human"] {
        assert!(md.contains(needle), "cli.md lacks {needle}");
    }
    assert!(!md.contains("sim-device"), "hidden commands stay out of the reference");
}
