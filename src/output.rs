//! Atomic output files and CSV formatting.
//!
//! Each output is staged as a hidden temporary file in its target's directory (created before
//! the computation, so a missing or read-only directory fails fast), filled, and renamed onto
//! the target only once every output of the command has been written. On any error the
//! temporary files are deleted, so a failed command leaves no output file, partial or whole.
//! What may be replaced, and the cleanup after signals and kills: [`crate::file_safety`].

use crate::file_safety::{STAGED, TEMP_MARK, check_target, lock, remove_stale_temporaries};
use anyhow::{Context, Result, bail};
use std::io::{BufWriter, Write};

pub use crate::csv_sink::CsvSink;
use std::path::{Path, PathBuf};
use tempfile::NamedTempFile;

/// The outputs the writing commands share: the command's file (`--out`) and an optional figure
/// (`--plot`, SVG). Flattened into a command's arguments, which says what they hold with
/// `#[command(mut_arg("out", …), mut_arg("plot", …))]`.
#[derive(Debug, clap::Args)]
pub struct OutputArgs {
    /// Output file.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,

    /// Also plot (SVG).
    #[arg(long, value_name = "PLOT.svg")]
    pub plot: Option<PathBuf>,
}

impl OutputArgs {
    /// Stages `--out` and, when given, `--plot` (before any computation: a bad path fails fast).
    pub fn stage(&self) -> Result<(StagedFile, Option<StagedFile>)> {
        Ok((StagedFile::create("--out", &self.out)?, StagedFile::optional("--plot", self.plot.as_deref())?))
    }
}

/// An output file being written: a temporary file next to its final path, or (path `-`) a
/// buffer written to standard output on commit.
#[derive(Debug)]
pub struct StagedFile {
    flag: &'static str,
    path: PathBuf,
    target: Target,
}

/// Where a staged output's bytes wait.
#[derive(Debug)]
enum Target {
    File(NamedTempFile),
    Stdout(Vec<u8>),
}

/// The path that names standard output.
const STDOUT: &str = "-";

impl StagedFile {
    /// Reserves a temporary file for `path`, the value of option `flag` (named in errors).
    pub fn create(flag: &'static str, path: &Path) -> Result<Self> {
        if path.as_os_str() == STDOUT {
            crate::report::take_stdout();
            return Ok(Self { flag, path: path.to_path_buf(), target: Target::Stdout(Vec::new()) });
        }
        if path.is_dir() {
            bail!("{flag}: {} is a directory", path.display());
        }
        if path.as_os_str().to_string_lossy().ends_with(std::path::MAIN_SEPARATOR) {
            bail!("{flag}: {} ends with a path separator: name a file", path.display());
        }
        let permissions = check_target(flag, path)?;
        let dir = match path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            bail!("{flag}: directory {} does not exist", dir.display());
        }
        let stem = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        remove_stale_temporaries(dir);
        let prefix = format!(".{stem}{TEMP_MARK}{}.", std::process::id());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Like any new file: 0666 less the umask (tempfile's default 0600 would stick).
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let mut staged = lock(&STAGED);
        let temp =
            builder.tempfile_in(dir).with_context(|| format!("{flag}: cannot create a file in {}", dir.display()))?;
        staged.push(temp.path().to_path_buf());
        drop(staged);
        if let Some(permissions) = permissions {
            temp.as_file()
                .set_permissions(permissions)
                .with_context(|| format!("{flag}: cannot set the mode of {}", temp.path().display()))?;
        }
        Ok(Self { flag, path: path.to_path_buf(), target: Target::File(temp) })
    }

    /// Reserves a temporary file for `path` if it is given.
    pub fn optional(flag: &'static str, path: Option<&Path>) -> Result<Option<Self>> {
        path.map(|p| Self::create(flag, p)).transpose()
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A buffered writer into the temporary file (or the standard-output buffer).
    pub fn writer(&mut self) -> BufWriter<Box<dyn Write + '_>> {
        match &mut self.target {
            Target::File(temp) => BufWriter::new(Box::new(temp.as_file_mut())),
            Target::Stdout(buffer) => BufWriter::new(Box::new(buffer)),
        }
    }

    /// Writes all of `bytes` to the temporary file; a CSV with a NaN or infinite field is
    /// refused (the last guard before a rig reads it).
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        let flag = self.flag;
        let csv = self.path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if (csv || self.path.as_os_str() == STDOUT)
            && let Some((line, field)) = non_finite_field(bytes)
        {
            bail!("{flag}: refusing to write {}: line {line} holds the non-finite value {field}", self.path.display());
        }
        let path = self.path.display().to_string();
        let mut writer = self.writer();
        writer.write_all(bytes).and_then(|()| writer.flush()).with_context(|| format!("{flag}: cannot write {path}"))
    }

    /// Writes `value` as pretty JSON and a final newline.
    pub fn write_json(&mut self, value: &impl serde::Serialize) -> Result<()> {
        let mut text = serde_json::to_string_pretty(value)?;
        text.push('\n');
        self.write_all(text.as_bytes())
    }

    /// Writes a drawn figure, or fails with the flag when it could not be drawn.
    pub fn write_svg(&mut self, svg: finopt_plot::Result<String>) -> Result<()> {
        // The plot's error says "cannot draw the plot: …" itself.
        let svg = svg.with_context(|| self.flag.to_string())?;
        self.write_all(svg.as_bytes())
    }

    /// Writes a CSV of `header` and `rows` (numbers in their shortest exact form).
    pub fn write_csv<R: AsRef<[f64]>>(&mut self, header: &[String], rows: impl IntoIterator<Item = R>) -> Result<()> {
        let context = self.error_context();
        let write = || -> Result<()> {
            let mut sink = CsvSink::new(self.writer(), header)?;
            for row in rows {
                sink.row(row.as_ref())?;
            }
            sink.finish()
        };
        write().context(context)
    }

    fn error_context(&self) -> String {
        format!("{}: cannot write {}", self.flag, self.path.display())
    }
}

/// The first CSV field that spells a non-finite number (`NaN`, `inf`, `-inf`), with its 1-based
/// line.
fn non_finite_field(bytes: &[u8]) -> Option<(usize, String)> {
    let text = String::from_utf8_lossy(bytes);
    text.lines().enumerate().find_map(|(k, line)| {
        line.split(',')
            .map(str::trim)
            .find(|field| field.parse::<f64>().is_ok_and(|v| !v.is_finite()))
            .map(|field| (k + 1, field.to_string()))
    })
}

/// `path` with its directory resolved (the file itself need not exist yet).
fn resolved(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    match (dir.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Checks that no two outputs of one command name the same file.
pub fn check_distinct(files: &[&StagedFile]) -> Result<()> {
    check_outputs(&files.iter().map(|f| Some(*f)).collect::<Vec<_>>())
}

/// Checks that no two of the given outputs (`None`: not asked for) name the same file.
pub fn check_outputs(files: &[Option<&StagedFile>]) -> Result<()> {
    let files: Vec<&StagedFile> = files.iter().flatten().copied().collect();
    for (i, a) in files.iter().enumerate() {
        for b in &files[..i] {
            if resolved(&a.path) == resolved(&b.path) {
                bail!("{} and {} name the same file {}", b.flag, a.flag, a.path.display());
            }
        }
    }
    Ok(())
}

/// Flushes every staged file to disk, then renames each onto its final path; returns the
/// paths, comma-separated (for a `wrote …` line).
pub fn commit(files: Vec<StagedFile>) -> Result<String> {
    for file in &files {
        if let Target::File(temp) = &file.target {
            temp.as_file().sync_all().with_context(|| file.error_context())?;
            check_target(file.flag, &file.path)?;
        }
    }
    let written: Vec<String> = files
        .iter()
        .map(|f| if let Target::Stdout(_) = f.target { "standard output".into() } else { f.path.display().to_string() })
        .collect();
    for file in files {
        let context = file.error_context();
        match file.target {
            Target::File(temp) => {
                let mut staged = lock(&STAGED);
                staged.retain(|t| t != temp.path());
                temp.persist(&file.path).map_err(|e| e.error).context(context)?;
            }
            Target::Stdout(bytes) => {
                let mut stdout = std::io::stdout().lock();
                stdout.write_all(&bytes).and_then(|()| stdout.flush()).context(context)?;
            }
        }
    }
    Ok(written.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staged_files_appear_only_on_commit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        let mut file = StagedFile::create("--out", &path).unwrap();
        file.write_all(b"x\n").unwrap();
        assert!(!path.exists());
        commit(vec![file]).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "x\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left");

        let other = dir.path().join("b.csv");
        let file = StagedFile::create("--out", &other).unwrap();
        drop(file);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "dropped file cleaned up");
    }

    #[test]
    fn errors_name_the_flag() {
        let dir = tempfile::tempdir().unwrap();
        let err = StagedFile::create("--plot", &dir.path().join("no/such/dir/p.svg")).unwrap_err();
        assert!(format!("{err:#}").starts_with("--plot: directory ") && format!("{err:#}").ends_with("does not exist"));
        let err = StagedFile::create("--out", dir.path()).unwrap_err();
        assert!(format!("{err:#}").contains("is a directory"), "{err:#}");
        let a = StagedFile::create("--out", &dir.path().join("x")).unwrap();
        let b = StagedFile::create("--plot", &dir.path().join(".").join("x")).unwrap();
        assert!(check_distinct(&[&a, &b]).unwrap_err().to_string().contains("same file"));
    }

    #[test]
    fn non_finite_values_are_never_written() {
        assert_eq!(non_finite_field(b"t_s,q\n0,1\n1,NaN\n"), Some((3, "NaN".into())));
        assert_eq!(non_finite_field(b"a\n-inf\n"), Some((2, "-inf".into())));
        assert_eq!(non_finite_field(b"name,info\n1e308,2\n"), None);
        let dir = tempfile::tempdir().unwrap();
        let mut file = StagedFile::create("--out", &dir.path().join("x.csv")).unwrap();
        assert!(file.write_all(b"a\nNaN\n").unwrap_err().to_string().contains("line 2"));
        let mut sink = CsvSink::new(Vec::new(), &["a".to_string()]).unwrap();
        assert!(sink.row(&[f64::INFINITY]).is_err());
    }
}
