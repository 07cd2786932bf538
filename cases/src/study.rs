//! A study: several runs of a case into one folder, each logged, each read back from its log
//! (so that a study's table rows are computed as a single run's report computes them).

use crate::case::{Case, Scene};
use crate::failure::Failure;
use crate::report::{Outputs, RunLog};
use crate::runner::{run_recorded, Progress};
use std::path::{Path, PathBuf};

/// Where a study writes and how it shows its progress.
pub struct Study<'a> {
    /// The study's folder: its logs (`run-NAME.mcap`) and its outputs.
    pub out: PathBuf,
    /// Shown for each run.
    pub progress: &'a dyn Progress,
    /// Print each run's figures as it ends.
    pub verbose: bool,
    /// Replace outputs of an earlier study in `out`.
    pub force: bool,
}

/// One run of a study, read back from its log.
pub struct StudyRun<C> {
    pub name: String,
    pub log: RunLog<C>,
    /// The log's path.
    pub path: PathBuf,
}

impl<'a> Study<'a> {
    /// A study writing into `out`, showing nothing.
    pub fn quiet(out: &Path) -> Study<'static> {
        Study {
            out: out.to_path_buf(),
            progress: &crate::runner::Quiet,
            verbose: false,
            force: true,
        }
    }

    /// Run `scene`, logged as `run-NAME.mcap` in the study's folder, and read it back. A
    /// scene refused at its start (a setting that cannot work) is an `Err` with exit code 2;
    /// a run that diverges is a run (its log says where).
    pub fn run<C: Case>(&self, scene: &Scene<C>, name: &str) -> Result<StudyRun<C>, Failure> {
        std::fs::create_dir_all(&self.out)
            .map_err(|e| Failure::other(format!("{}: {e}", self.out.display())))?;
        let file: String = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let path = self.out.join(format!("run-{file}.mcap"));
        run_recorded(scene, &path, false, self.progress)?;
        let log = RunLog::open(&path)?;
        Ok(StudyRun {
            name: name.to_string(),
            log,
            path,
        })
    }

    /// The study's outputs (staged, moved into its folder together).
    pub fn outputs(&self) -> Result<Outputs, Failure> {
        Outputs::new(&self.out, self.force)
    }
}
