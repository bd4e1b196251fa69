//! Command line: parses arguments, loads a job, calls the library, shows progress.

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use panelize::job::Job;
use panelize::pipeline::{self, Progress};
use panelize::solver::IterationRecord;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// From a freeform design surface to fabrication data: planar glass panels and beam grids,
/// developable sheet strips and hot-wire foam moulds, as cut sheets, schedules, beam lists,
/// G-code and a report.
#[derive(Parser)]
#[command(name = "panelize", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print nothing but errors.
    #[arg(long, short, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a job file (or, without one, the embedded default sample).
    Run {
        /// Job file (TOML). Without it the embedded default job runs.
        job: Option<PathBuf>,
        /// Output folder (default: the job's `output.dir`, else `out`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the quality figures of a polygon mesh without optimising it.
    Check {
        /// Mesh file (OBJ or OFF).
        mesh: PathBuf,
        /// Design surface mesh to measure closeness against.
        #[arg(long)]
        surface: Option<PathBuf>,
        /// Write the figures as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

/// Progress bar over solver iterations; silent with `--quiet`.
struct Bar {
    bar: Option<ProgressBar>,
}

impl Progress for Bar {
    fn stage(&mut self, message: &str) {
        if let Some(b) = &self.bar {
            b.set_message(message.to_string());
            b.tick();
        }
    }
    fn iteration(&mut self, level: usize, record: &IterationRecord) {
        if let Some(b) = &self.bar {
            b.inc(1);
            b.set_message(format!(
                "level {} iteration {:>3}  {}",
                level + 1,
                record.iteration,
                record
                    .figures
                    .iter()
                    .map(|(name, v)| format!("max {} {v:.2e}", name.replace('_', " ")))
                    .collect::<Vec<_>>()
                    .join("  ")
            ));
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            // Library errors already say file, line or element; their sources add nothing.
            match e.downcast_ref::<panelize::Error>() {
                Some(err) => say_err(&format!("error: {err}")),
                None => say_err(&format!("error: {e:#}")),
            }
            // An error is bad input or usage; outcomes of the design are written and exit 1.
            ExitCode::from(2)
        }
    }
}

/// Prints to standard output; a closed or full stdout must not change the exit code (the outputs
/// are written by then), so write errors are ignored rather than panicking as `print!` does.
fn say(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

/// Prints a line to standard error, ignoring write errors like [`say`].
fn say_err(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run { job, out } => {
            let job = match &job {
                Some(path) => Job::load(path).map_err(panelize::Error::from)?,
                None => Job::default_job(),
            };
            let out_dir = out
                .or_else(|| job.output.dir.as_ref().map(|d| job.resolve(d)))
                .unwrap_or_else(|| PathBuf::from("out"));
            let bar = (!cli.quiet).then(|| {
                let b = ProgressBar::new_spinner();
                b.set_style(
                    ProgressStyle::with_template(
                        "{spinner} [{elapsed_precise}] {pos} iterations  {msg}",
                    )
                    .expect("static template"),
                );
                b
            });
            let mut progress = Bar { bar };
            let result = pipeline::run(&job, &out_dir, &mut progress);
            if let Some(b) = &progress.bar {
                b.finish_and_clear();
            }
            let report = result?;
            if !cli.quiet {
                say(&pipeline::summary(&report, &out_dir));
            }
            Ok(if report.ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::Check {
            mesh,
            surface,
            json,
        } => {
            // The figures never replace what they measure (compared as files, so another
            // spelling, a symbolic or a hard link of an input is caught too).
            if let Some(path) = &json {
                let inputs = [
                    Some(("mesh", &mesh)),
                    surface.as_ref().map(|s| ("--surface", s)),
                ];
                if let Some((what, input)) = inputs
                    .into_iter()
                    .flatten()
                    .find(|(_, input)| panelize::export::stage::same_file(path, input))
                {
                    anyhow::bail!(
                        "{}: is the {what} file {} of this check; write the figures to another file \
                         (--json figures.json)",
                        path.display(),
                        input.display()
                    );
                }
            }
            let figures = pipeline::check(&mesh, surface.as_deref())?;
            if !cli.quiet {
                say(&pipeline::figures_table(&figures));
            }
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(
                    &serde_json::json!({ "mesh": mesh, "figures": figures }),
                )?;
                panelize::export::stage::write_atomic(&path, text.as_bytes())
                    .with_context(|| format!("{}: cannot write", path.display()))?;
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
