//! The command line's reference, generated from its clap definition so that it cannot drift
//! from the code: `docs/cli.md` (every command and flag, in Markdown) and the man pages
//! `docs/man/acrl.1` and `docs/man/acrl-<command>.1`. `acrl reference` writes them; a test
//! compares the committed files with what this build generates.

use crate::cli::Cli;
use clap::CommandFactory;
use std::path::{Path, PathBuf};

/// Why the reference could not be written; names the folder or file.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// A folder of the reference could not be created.
    #[error("{path}: {source}")]
    CreateDir { path: PathBuf, source: std::io::Error },
    /// A file of the reference could not be written.
    #[error("{path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
}

/// Each file of the reference, as its path under the docs folder and its content.
pub fn files() -> Vec<(PathBuf, Vec<u8>)> {
    let options = clap_markdown::MarkdownOptions::new().show_footer(false);
    let markdown = clap_markdown::help_markdown_custom::<Cli>(&options);
    let mut files = vec![(PathBuf::from("cli.md"), markdown.into_bytes())];
    let mut cmd = Cli::command().disable_help_subcommand(true);
    // Built, the subcommands carry their display names (`acrl-run`), the pages' names.
    cmd.build();
    let pages = std::iter::once(&cmd).chain(cmd.get_subcommands().filter(|s| !s.is_hide_set()));
    for page in pages {
        let man = clap_mangen::Man::new(page.clone());
        let mut roff = Vec::new();
        man.render(&mut roff).expect("rendering into memory");
        files.push((PathBuf::from("man").join(man.get_filename()), roff));
    }
    files
}

/// Writes the reference into `docs`; the paths written.
pub fn write(docs: &Path) -> Result<Vec<PathBuf>, ReferenceError> {
    let mut written = Vec::new();
    for (path, content) in files() {
        let path = docs.join(path);
        if let Some(folder) = path.parent() {
            std::fs::create_dir_all(folder)
                .map_err(|source| ReferenceError::CreateDir { path: folder.to_path_buf(), source })?;
        }
        std::fs::write(&path, content)
            .map_err(|source| ReferenceError::Write { path: path.clone(), source })?;
        written.push(path);
    }
    Ok(written)
}
