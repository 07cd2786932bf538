//! `sph validate [--quick]`: every case's validation runs at a reduced size against its
//! reference, in one table; exit 1 if any check fails.

use clap::Args;
use sph_cases::{Check, Failure, Registry, Study};
use std::path::PathBuf;

#[derive(Args, Clone)]
pub struct ValidateArgs {
    /// The smallest sizes that still tell (what CI runs); without it, the larger ones.
    #[arg(long)]
    pub quick: bool,
    /// Only this case (repeatable; default: every case).
    #[arg(long)]
    pub case: Vec<String>,
    /// Where the runs' logs go (default: a temporary folder, removed afterwards).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn validate(registry: &Registry, args: ValidateArgs) -> Result<(), Failure> {
    let keep = args.out.is_some();
    let out = args.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("sph-validate-{}", std::process::id()))
    });
    for name in &args.case {
        if registry.get(name).is_none() {
            return Err(Failure::input(format!("--case: no case `{name}`")));
        }
    }
    let study = Study::quiet(&out);
    let mut checks: Vec<Check> = Vec::new();
    for e in registry.entries() {
        if !args.case.is_empty() && !args.case.iter().any(|c| c == e.name) {
            continue;
        }
        checks.extend(e.validation(args.quick, &study)?);
    }
    if !keep {
        let _ = std::fs::remove_dir_all(&out);
    }
    println!("| case | figure | reference | value | tolerance | pass |");
    println!("|---|---|---|---|---|---|");
    for c in &checks {
        println!(
            "| {} | {} | {} | {:.4e} | {} | {} |",
            c.case,
            c.figure,
            c.reference,
            c.value,
            c.tolerance,
            if c.pass { "yes" } else { "NO" }
        );
    }
    let failed = checks.iter().filter(|c| !c.pass).count();
    if failed > 0 {
        return Err(Failure::other(format!(
            "{failed} of {} checks failed",
            checks.len()
        )));
    }
    println!("all {} checks passed", checks.len());
    Ok(())
}
