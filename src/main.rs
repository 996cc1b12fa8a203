//! The `vibrating_valve` command. With no arguments it builds the FMU and demonstrates it
//! on the paper's default case.

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vibrating_valve::demo::{self, Case};
use vibrating_valve::fmi::import::Library;
use vibrating_valve::model::TABLE3;
use vibrating_valve::{model_description, package, physics, variables};

#[derive(Parser)]
#[command(
    version,
    about = "The VibratingValve FMU (FMI 2.0 Co-Simulation) and its tools"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Write fmu/VibratingValve.fmu (and refresh modelDescription/modelDescription.xml).
    Package,
    /// Run Table 3's 60 Hz case through the FMU's C API and print the pulsation.
    Demo,
    /// Print the modelDescription.xml.
    Xml,
    /// Print the table of variables as Markdown.
    Variables,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn package_fmu() -> Result<PathBuf, String> {
    let lib = package::built_library().map_err(|e| e.to_string())?;
    let fmu = package::package(&root(), &lib).map_err(|e| e.to_string())?;
    println!(
        "wrote {}",
        fmu.strip_prefix(root()).unwrap_or(&fmu).display()
    );
    Ok(fmu)
}

fn demo(library: &Path) -> Result<(), String> {
    let lib = Library::load(library)?;
    let params = variables::defaults().params;
    println!(
        "\nVibratingValve at seed Table 2: f0 = {:.2} Hz, damping ratio {:.3}",
        physics::natural_frequency(&params),
        physics::damping_ratio(&params)
    );
    let (f, w0) = TABLE3[6];
    println!(
        "Table 3 case f = {f} Hz, w0 = {} mm, 2 s at a communication step of 1e-4 s through the C API;\n\
         means and the p2 amplitude at {f} Hz over the last second:\n",
        w0 * 1e3
    );
    println!(
        "{:<24} {:>10} {:>10} {:>10} {:>16} {:>12}",
        "form", "p1 [bar]", "p2 [bar]", "X [mm]", "p2 at f [bar]", "x real time"
    );
    for (label, relative_opening) in [("paper (absolute X)", false), ("relative opening", true)] {
        let case = Case {
            f,
            w0,
            relative_opening,
            c_k2: None,
        };
        let r = demo::run(&lib, &case, None, 2.0, 1e-4)?;
        println!(
            "{label:<24} {:>10.4} {:>10.4} {:>10.4} {:>16.5} {:>12.0}",
            r.p1_mean * 1e-5,
            r.p2_mean * 1e-5,
            r.x_mean * 1e3,
            r.p2_amplitude * 1e-5,
            2.0 / r.stepping.as_secs_f64()
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => package_fmu().and_then(|_| {
            package::built_library()
                .map_err(|e| e.to_string())
                .and_then(|lib| demo(&lib))
        }),
        Some(Command::Package) => package_fmu().map(|_| ()),
        Some(Command::Demo) => package::built_library()
            .map_err(|e| e.to_string())
            .and_then(|lib| demo(&lib)),
        Some(Command::Xml) => {
            print!("{}", model_description::xml());
            Ok(())
        }
        Some(Command::Variables) => {
            print!("{}", variables::markdown_table());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
