//! `houle validate`: run validation cases, write the report, exit 1 when a
//! case fails.

use houle_validate::{CASES, CaseResult, Mode, report};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `houle validate`.
#[derive(clap::Args, Debug, Clone)]
pub struct ValidateArgs {
    /// Cases to run (default: all). `houle validate --list` names them.
    #[arg(value_name = "CASE")]
    pub cases: Vec<String>,
    /// Coarse, fast versions (the ones the test suite runs).
    #[arg(long)]
    pub quick: bool,
    /// Report directory (default: out/validation, or out/validation-quick).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// List the cases and exit.
    #[arg(long)]
    pub list: bool,
    /// Number of worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// Runs `houle validate`.
pub fn main(args: ValidateArgs) -> ExitCode {
    if args.list {
        for c in CASES {
            println!("{:<14} {}", c.name, c.title);
        }
        return ExitCode::SUCCESS;
    }
    let mut selected = Vec::new();
    for name in &args.cases {
        match houle_validate::case(name) {
            Some(c) => selected.push(c),
            None => {
                let names: Vec<&str> = CASES.iter().map(|c| c.name).collect();
                eprintln!(
                    "error: no validation case named `{name}`; cases are {}",
                    names.join(", ")
                );
                return ExitCode::from(2);
            }
        }
    }
    if selected.is_empty() {
        selected = CASES.iter().collect();
    }
    let mode = if args.quick { Mode::Quick } else { Mode::Full };
    let dir = args.report.clone().unwrap_or_else(|| {
        PathBuf::from(if args.quick {
            "out/validation-quick"
        } else {
            "out/validation"
        })
    });
    let mut results: Vec<CaseResult> = Vec::new();
    for c in selected {
        eprintln!("validate: {} ({}) ...", c.name, c.title);
        let r = match houle_validate::run_case(c, mode) {
            Ok(r) => r,
            Err(e) => CaseResult::failed(c.name, mode, &e),
        };
        for m in &r.metrics {
            eprintln!(
                "  {:<4} {}: {} (tolerance {})",
                if m.pass { "ok" } else { "FAIL" },
                m.name,
                houle_validate::fmt_num(m.value),
                m.tolerance.describe()
            );
        }
        for n in r.notes.iter().filter(|n| n.starts_with("error")) {
            eprintln!("  {n}");
        }
        eprintln!("  ({:.1} s)", r.wall_s);
        results.push(r);
        // Rewrite the report after each case, so that an interrupted run
        // keeps what it measured.
        if let Err(e) = report::write(&dir, &results) {
            eprintln!("error: writing the report in {}: {e}", dir.display());
            return ExitCode::from(2);
        }
    }
    let failed: Vec<&str> = results
        .iter()
        .filter(|r| !r.pass())
        .map(|r| r.case)
        .collect();
    println!(
        "{} of {} cases pass; report: {}",
        results.len() - failed.len(),
        results.len(),
        dir.join("report.md").display()
    );
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        println!("failed: {}", failed.join(", "));
        ExitCode::from(1)
    }
}
