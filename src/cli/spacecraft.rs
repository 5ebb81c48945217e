//! `calval spacecraft`: check a spacecraft file and print what calval reads from it, or write a
//! commented template to start one from.

use std::path::PathBuf;

use calval::bundled::TNS0_2_SPACECRAFT;
use calval::io::paths::{self, InputPath, OutputPath};
use calval::io::staging::Staging;
use calval::spacecraft::{Spacecraft, summary};
use clap::{Args, Subcommand};

use super::{CliError, Outcome};

#[derive(Args)]
pub struct SpacecraftArgs {
    #[command(subcommand)]
    command: SpacecraftCommand,
}

#[derive(Subcommand)]
enum SpacecraftCommand {
    /// Reads and checks a spacecraft file (every key, range and unit) and prints a summary.
    Check {
        /// The spacecraft file (TOML).
        file: PathBuf,
    },
    /// Writes a commented template (the TNS-0 No. 2 file, every choice explained) to edit.
    Template {
        /// The file to write; it must not exist yet.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The first lines of a template: what it is and what to change.
const TEMPLATE_HEADER: &str = "\
# calval spacecraft file template, from the bundled TNS-0 No. 2 description (`calval spacecraft
# template`). Replace every value with your spacecraft's, keep the unit in each key, and check the
# result with `calval spacecraft check FILE`. [orbit] tle names your element sets, relative to this
# file (or give --tle to each command).
#
";

pub fn run(args: &SpacecraftArgs) -> Result<Outcome, CliError> {
    match &args.command {
        SpacecraftCommand::Check { file } => {
            paths::check(&[InputPath::new("spacecraft file", file)], &[])?;
            let sc = Spacecraft::read_toml(file)?;
            println!("{}: a valid spacecraft file", file.display());
            for line in summary::lines(&sc) {
                println!("  {line}");
            }
            Ok(Outcome::Success)
        }
        SpacecraftCommand::Template { out } => {
            if out.exists() {
                return Err(CliError(format!(
                    "{}: cannot write the template: the file exists (choose another name, or remove it first)",
                    out.display()
                )));
            }
            paths::check(&[], &[OutputPath::file("--out", out)])?;
            let text = format!(
                "{TEMPLATE_HEADER}{}",
                TNS0_2_SPACECRAFT.text.replace(
                    "tle = \"../../fixtures/tle/iss-2017.tle\"",
                    "# tle = \"elements.tle\""
                )
            );
            let mut staging = Staging::new();
            staging.stage(out, text.as_bytes())?;
            staging.commit()?.finish();
            eprintln!(
                "calval: wrote the template {}; edit it, then run `calval spacecraft check {}`",
                out.display(),
                out.display()
            );
            Ok(Outcome::Success)
        }
    }
}
