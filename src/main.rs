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
    /// Sweep the frame-vibration frequency: p2 pulsation against frequency, resonance
    /// peaks, the bands above a threshold, and what to change (sensitivities).
    Sweep(SweepArgs),
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Lowest frequency [Hz].
    #[arg(long, default_value_t = 1.0)]
    from: f64,
    /// Highest frequency [Hz].
    #[arg(long, default_value_t = 200.0)]
    to: f64,
    /// Frequency step [Hz].
    #[arg(long, default_value_t = 1.0)]
    step: f64,
    /// Constant displacement amplitude of the frame [m] (default 0.4 mm, as in Table 3).
    #[arg(long, conflicts_with = "acceleration")]
    displacement: Option<f64>,
    /// Constant acceleration amplitude of the frame [m/s2], as vibration is measured.
    #[arg(long)]
    acceleration: Option<f64>,
    /// Orifice opening relative to the vibrating body instead of the paper's absolute X.
    #[arg(long)]
    relative: bool,
    /// Report the frequencies where the p2 amplitude exceeds this [bar].
    #[arg(long, default_value_t = 0.3)]
    threshold: f64,
    /// Directory for sweep.csv and sweep.svg.
    #[arg(long, default_value = "report")]
    out: PathBuf,
}

fn sweep(args: &SweepArgs) -> Result<(), String> {
    use vibrating_valve::study::{sweep as sw, Run};
    if !(args.from > 0.0 && args.to >= args.from && args.step > 0.0) {
        return Err(format!(
            "need 0 < --from <= --to and --step > 0 (got {}, {}, {})",
            args.from, args.to, args.step
        ));
    }
    let amplitude = match (args.displacement, args.acceleration) {
        (_, Some(a)) if a.is_finite() && a > 0.0 => sw::Amplitude::Acceleration(a),
        (_, Some(a)) => return Err(format!("--acceleration {a}: must be > 0")),
        (Some(w), None) if w.is_finite() && w > 0.0 => sw::Amplitude::Displacement(w),
        (Some(w), None) => return Err(format!("--displacement {w}: must be > 0")),
        (None, None) => sw::Amplitude::Displacement(0.4e-3),
    };
    let base = Run::default().with_flag("relative_opening", args.relative);
    let s = sw::Sweep::range(args.from, args.to, args.step, amplitude, base);
    let start = std::time::Instant::now();
    let points = s.run(true)?;
    let elapsed = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let csv_path = args.out.join("sweep.csv");
    std::fs::write(&csv_path, sw::csv(&points))
        .map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let svg_path = args.out.join("sweep.svg");
    let form = if args.relative {
        "relative opening"
    } else {
        "paper's form"
    };
    let what = match amplitude {
        sw::Amplitude::Displacement(w) => format!("{} mm displacement", w * 1e3),
        sw::Amplitude::Acceleration(a) => format!("{a} m/s2 acceleration"),
    };
    sw::plot(
        &points,
        Some(args.threshold * 1e5),
        &format!("p2 pulsation, {form}, {what}"),
        &svg_path,
    )?;
    println!(
        "{} frequencies from {} to {} Hz ({form}, {what}) in {elapsed:.2} s; wrote {} and {}",
        points.len(),
        args.from,
        args.to,
        csv_path.display(),
        svg_path.display()
    );
    let peaks = sw::peaks(&points);
    println!("\nresonance peaks of the p2 amplitude:");
    for &i in peaks.iter().take(5) {
        println!(
            "  {:>7.1} Hz  {:>9.5} bar",
            points[i].f,
            points[i].p2_amplitude * 1e-5
        );
    }
    let bands = sw::bands_above(&points, args.threshold * 1e5);
    if bands.is_empty() {
        println!(
            "\nthe p2 pulsation stays below {} bar at every frequency swept",
            args.threshold
        );
    } else {
        println!(
            "\nframe-vibration frequencies at which the p2 pulsation exceeds {} bar:",
            args.threshold
        );
        for (lo, hi) in bands {
            println!("  {lo:.1} to {hi:.1} Hz");
        }
    }
    if let Some(&top) = peaks.first() {
        let sens = sw::sensitivities(&s, points[top].f, args.step.min(2.0), 0.1)?;
        println!(
            "\nwhat to change: sensitivity of the largest peak ({:.1} Hz) to each parameter",
            points[top].f
        );
        println!(
            "  {:<6} {:>22} {:>22}",
            "", "d ln(amplitude)/d ln(p)", "d f_peak/d ln(p) [Hz]"
        );
        for x in sens {
            let note = if x.reliable {
                ""
            } else {
                "  (the peak left the window: edge values)"
            };
            println!(
                "  {:<6} {:>22.3} {:>22.2}{note}",
                x.parameter, x.amplitude, x.frequency
            );
        }
        println!(
            "  (a negative amplitude sensitivity means that raising the parameter lowers the peak)"
        );
    }
    Ok(())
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
        Some(Command::Sweep(args)) => sweep(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
