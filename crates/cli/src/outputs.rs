//! Where a run writes, decided and claimed before its first step.
//!
//! - The MCAP file: `--out FILE`; else, with `--resume FILE`, that file (the run
//!   continues into it); else beside `--summary`; else `runs/<case>.mcap`, or the first
//!   of `runs/<case>-2.mcap`, `-3`, ... that is free together with its summary.
//! - The summary: `--summary FILE`, else beside the MCAP file (`.json`).
//! - An existing file is never written over, except with `--overwrite`, and except the
//!   file a resumed run continues into and that file's summary.
//! - The case file, the MCAP file and the summary are three different files, and the
//!   file resumed from is no output but the MCAP file that continues it.
//! - Each output is claimed before the first step ([`sph_io::claim`]: folder made,
//!   file opened and locked), so an unwritable path, or a file another run is
//!   writing, is refused before any work is done.

use std::fs::File;
use std::path::{Path, PathBuf};

use anyhow::Context;
use sph_io::SummaryFile;
use sph_io::claim::{Claim, Existing, claim, hold};

/// What the command line asked for.
pub struct Request<'a> {
    pub case: &'a Path,
    pub out: Option<&'a Path>,
    pub summary: Option<&'a Path>,
    pub no_output: bool,
    pub resume: Option<&'a Path>,
    pub overwrite: bool,
}

/// A run's claimed outputs.
pub struct Outputs {
    /// The MCAP file being written, and where it ends up: the same path, or for a run
    /// continuing into the file it resumes from, that file (renamed over at the end).
    pub mcap: Option<(Claim, PathBuf)>,
    pub summary: Option<SummaryFile>,
    /// The file resumed from, locked while it is read and, when continued into, replaced.
    _source: Option<File>,
    /// Files this run created, removed if the run fails before writing them.
    created: Vec<PathBuf>,
}

/// The default MCAP file of case file `case`: `runs/<stem>.mcap`.
fn default_stem(case: &Path) -> String {
    case.file_stem().map_or("run".into(), |s| s.to_string_lossy().to_string())
}

impl Outputs {
    /// Decides the outputs of `request`, checks them against each other and against the
    /// inputs, and claims them, in folder `base` for the default `runs/` (the working
    /// directory for the command line).
    pub fn claim(request: &Request, base: &Path) -> anyhow::Result<Outputs> {
        let continues = request.out.is_none() && !request.no_output && request.resume.is_some();
        let explicit = request.out.map(Path::to_path_buf).or_else(|| {
            if continues {
                request.resume.map(Path::to_path_buf)
            } else {
                request.summary.map(|s| s.with_extension("mcap"))
            }
        });
        let mcap = (!request.no_output).then_some(explicit.clone()).flatten();
        let summary =
            request.summary.map(Path::to_path_buf).or_else(|| mcap.as_ref().map(|m| m.with_extension("json")));
        check_distinct(request, mcap.as_deref(), summary.as_deref())?;
        let continuing = match (&mcap, request.resume) {
            (Some(m), Some(r)) => same_file(m, r),
            _ => false,
        };
        let source = request.resume.map(|r| hold(r, continuing)).transpose()?;
        let mut outputs = Outputs { mcap: None, summary: None, _source: source, created: Vec::new() };
        match outputs.claim_files(request, base, mcap, summary, continuing) {
            Ok(()) => Ok(outputs),
            Err(e) => {
                // A refused run leaves nothing behind.
                let created = std::mem::take(&mut outputs.created);
                drop(outputs);
                Self::discard_unwritten(&created);
                Err(e)
            }
        }
    }

    fn claim_files(
        &mut self,
        request: &Request,
        base: &Path,
        mcap: Option<PathBuf>,
        summary: Option<PathBuf>,
        continuing: bool,
    ) -> anyhow::Result<()> {
        let outputs = self;
        let existing = if request.overwrite { Existing::Replace } else { Existing::Refuse };
        let refusal = |what: &str| {
            format!(
                "the {what} is not written over an existing file: pass --overwrite to replace it, or choose another path"
            )
        };
        match (&mcap, request.no_output) {
            (Some(path), _) if continuing => {
                // Written beside the file it continues and renamed over it at the end;
                // the partial file is this run's own scratch, replaced if a killed run left one.
                let partial = outputs.take(claim(&path.with_extension("mcap.partial"), Existing::Replace)?);
                outputs.mcap = Some((partial, path.clone()));
            }
            (Some(path), _) => {
                let mcap = claim(path, existing).with_context(|| refusal("run file (--out)"))?;
                outputs.mcap = Some((outputs.take(mcap), path.clone()));
            }
            (None, false) => {
                let (mcap, json) = claim_numbered(&base.join("runs"), &default_stem(request.case))?;
                let path = mcap.path.clone();
                outputs.mcap = Some((outputs.take(mcap), path));
                outputs.summary = Some(SummaryFile::from_claim(outputs.take(json)));
                return Ok(());
            }
            (None, true) => {}
        }
        if let Some(path) = summary {
            let existing = if continuing && request.summary.is_none() { Existing::Replace } else { existing };
            let file = claim(&path, existing).with_context(|| refusal("summary (--summary)"))?;
            outputs.summary = Some(SummaryFile::from_claim(outputs.take(file)));
        }
        Ok(())
    }

    /// Records a claim this run created, so a failed run can take it back.
    fn take(&mut self, claim: Claim) -> Claim {
        if claim.created {
            self.created.push(claim.path.clone());
        }
        claim
    }

    /// After a run failed with an error: removes the files it created and never wrote
    /// (still empty), so a refused run leaves nothing behind.
    pub fn discard_unwritten(paths: &[PathBuf]) {
        for path in paths {
            if std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() == 0) {
                let _ = std::fs::remove_file(path);
            }
        }
    }

    /// The files this run created.
    pub fn created(&self) -> Vec<PathBuf> {
        self.created.clone()
    }
}

/// The first free `dir/<stem>.mcap` (then `-2`, `-3`, ...) whose summary is free too,
/// both claimed: atomic, so two runs of one case started together get two files.
fn claim_numbered(dir: &Path, stem: &str) -> anyhow::Result<(Claim, Claim)> {
    for n in 1..10_000 {
        let name = if n == 1 { stem.to_string() } else { format!("{stem}-{n}") };
        let (mcap, json) = (dir.join(format!("{name}.mcap")), dir.join(format!("{name}.json")));
        if mcap.exists() || json.exists() {
            continue;
        }
        let mcap = match claim(&mcap, Existing::Refuse) {
            Ok(c) => c,
            Err(sph_io::OutputError::Exists { .. }) => continue, // taken meanwhile
            Err(e) => return Err(e.into()),
        };
        match claim(&json, Existing::Refuse) {
            Ok(json) => return Ok((mcap, json)),
            Err(sph_io::OutputError::Exists { .. }) => {
                let _ = std::fs::remove_file(&mcap.path);
            }
            Err(e) => return Err(e.into()),
        }
    }
    anyhow::bail!("{}: no free name for the run file from {stem}.mcap to {stem}-9999.mcap; pass --out", dir.display())
}

/// Refuses outputs that are the same file as an input or as each other.
fn check_distinct(request: &Request, mcap: Option<&Path>, summary: Option<&Path>) -> anyhow::Result<()> {
    let mut roles: Vec<(&str, &Path)> = vec![("the case file", request.case)];
    roles.extend(request.resume.map(|r| ("the file resumed from (--resume)", r)));
    let outputs = [("the run file", mcap), ("the summary", summary)];
    for (k, (output, path)) in outputs.iter().enumerate() {
        let Some(path) = path else { continue };
        for (input, other) in &roles {
            let continued = *output == "the run file" && input.starts_with("the file resumed");
            if !continued && same_file(path, other) {
                anyhow::bail!(
                    "{} would be {input} ({}): an input is never an output; choose another path",
                    output.replace("the ", "the output "),
                    path.display()
                );
            }
        }
        if let Some((other, Some(other_path))) = outputs.get(k + 1)
            && same_file(path, other_path)
        {
            anyhow::bail!(
                "{output} and {other} are the same file ({}): one would be written over the other; \
                 give --out and --summary different paths",
                path.display()
            );
        }
    }
    Ok(())
}

/// Whether two paths name one file, whether or not it exists yet (symbolic links,
/// `..` and hard links seen through).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return (x.dev(), x.ino()) == (y.dev(), y.ino());
        }
    }
    identity(a) == identity(b)
}

/// An absolute name for `path`: its longest existing ancestor resolved (links seen
/// through), the rest, which does not exist yet, with `.` and `..` applied.
fn identity(path: &Path) -> PathBuf {
    use std::path::Component;
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let parts: Vec<Component> = absolute.components().collect();
    let (mut name, rest) = (0..=parts.len())
        .rev()
        .find_map(|k| parts[..k].iter().collect::<PathBuf>().canonicalize().ok().map(|p| (p, &parts[k..])))
        .unwrap_or_else(|| (PathBuf::new(), &parts[..]));
    for part in rest {
        match part {
            Component::ParentDir => {
                name.pop();
            }
            Component::CurDir => {}
            other => name.push(other),
        }
    }
    name
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sph-cli-outputs-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn request<'a>(case: &'a Path) -> Request<'a> {
        Request { case, out: None, summary: None, no_output: false, resume: None, overwrite: false }
    }

    #[test]
    fn default_outputs_are_numbered_so_no_run_replaces_another() {
        let dir = scratch("numbered");
        let case = dir.join("plate.toml");
        std::fs::write(&case, "").unwrap();
        let first = Outputs::claim(&request(&case), &dir).unwrap();
        let second = Outputs::claim(&request(&case), &dir).unwrap();
        let names =
            |o: &Outputs| (o.mcap.as_ref().unwrap().1.clone(), o.summary.as_ref().unwrap().path().to_path_buf());
        assert_eq!(names(&first), (dir.join("runs/plate.mcap"), dir.join("runs/plate.json")));
        assert_eq!(names(&second), (dir.join("runs/plate-2.mcap"), dir.join("runs/plate-2.json")));
        // A summary left alone (its run file deleted) still keeps its name from being reused.
        drop((first, second));
        std::fs::remove_file(dir.join("runs/plate.mcap")).unwrap();
        let third = Outputs::claim(&request(&case), &dir).unwrap();
        assert_eq!(names(&third).0, dir.join("runs/plate-3.mcap"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn same_file_sees_through_dots_and_links_and_missing_files() {
        let dir = scratch("same");
        let a = dir.join("a.json");
        assert!(same_file(&a, &dir.join("x").join("..").join("a.json")), "a file not yet made");
        std::fs::write(&a, "{}").unwrap();
        std::fs::hard_link(&a, dir.join("b.json")).unwrap();
        assert!(same_file(&a, &dir.join("b.json")), "a hard link");
        assert!(!same_file(&a, &dir.join("c.json")));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
