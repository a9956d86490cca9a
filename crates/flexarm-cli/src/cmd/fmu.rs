//! `flexarm fmu SCENARIO --part plant|controller -o NAME.fmu`: writes an FMI 2.0
//! co-simulation unit of the scenario's plant or controller (docs/fmi.md).
//!
//! The FMU is a zip archive: `modelDescription.xml` (flexarm_fmi::Description),
//! `binaries/linux64/<modelIdentifier>.so` (the flexarm-fmi shared library),
//! `resources/scenario.toml` (the scenario as given, or with its angle files'
//! names made plain), the angle files it names, and `resources/flexarm-fmu.toml`
//! (the part and the GUID, which the library checks at fmi2Instantiate).
//!
//! The shared library: embedded in this binary at build time (build.rs: the
//! cdylib cargo builds beside flexarm-fmi's rlib), so that any `flexarm`,
//! installed with `cargo install` or not, writes FMUs; `FLEXARM_FMI_LIBRARY`
//! names another one (a library built in another profile), and a binary built
//! without it looks beside itself.

use crate::error::CliError;
use flexarm_fmi::unit::Unit;
use flexarm_fmi::{Description, Part};
use flexarm_core::Scenario;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

/// Arguments of `flexarm fmu`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Which half of the loop: the plant (torques in, sensors out) or the
    /// controller (the scenario's law: sensors in, torques out).
    #[arg(long, value_enum)]
    pub part: PartArg,
    /// The FMU to write [default: `<scenario name>-<part>.fmu` in the current directory].
    #[arg(short = 'o', long = "output", value_name = "NAME.fmu")]
    pub output: Option<PathBuf>,
    /// Overwrite the FMU if it exists.
    #[arg(long)]
    pub force: bool,
}

/// `--part`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PartArg {
    /// The arm in contact, with the scenario's sensor and actuator chains.
    Plant,
    /// The scenario's control law.
    Controller,
}

impl From<PartArg> for Part {
    fn from(p: PartArg) -> Self {
        match p {
            PartArg::Plant => Part::Plant,
            PartArg::Controller => Part::Controller,
        }
    }
}

/// The environment variable naming the shared library to ship instead of the
/// embedded one.
pub const LIBRARY_ENV: &str = "FLEXARM_FMI_LIBRARY";
/// The library's file name as cargo builds it.
const LIBRARY_FILE: &str = "libflexarm_fmi.so";

#[cfg(flexarm_fmi_embedded)]
const EMBEDDED: Option<&[u8]> = Some(include_bytes!(env!("FLEXARM_FMI_EMBEDDED")));
#[cfg(not(flexarm_fmi_embedded))]
const EMBEDDED: Option<&[u8]> = None;

/// The shared library's bytes: `$FLEXARM_FMI_LIBRARY`, else the embedded copy,
/// else `libflexarm_fmi.so` beside this binary; a clear error naming the fix
/// when none is there.
pub fn library() -> Result<Vec<u8>, CliError> {
    let read = |path: &Path, from: &str| -> Result<Vec<u8>, CliError> {
        let bytes = std::fs::read(path).map_err(|e| CliError::Input(format!("{}: {e} ({from})", path.display())))?;
        if !bytes.starts_with(b"\x7fELF") {
            return Err(CliError::Input(format!("{}: not a shared library (an ELF file) ({from})", path.display())));
        }
        Ok(bytes)
    };
    if let Some(path) = std::env::var_os(LIBRARY_ENV) {
        return read(Path::new(&path), &format!("named by {LIBRARY_ENV}"));
    }
    if let Some(bytes) = EMBEDDED {
        return Ok(bytes.to_vec());
    }
    let dir = std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf));
    if let Some(dir) = &dir {
        for path in [dir.join(LIBRARY_FILE), dir.join("deps").join(LIBRARY_FILE)] {
            if path.is_file() {
                return read(&path, "beside the flexarm binary");
            }
        }
    }
    Err(CliError::Input(format!(
        "this flexarm binary was built without the FMI units' shared library, and there is no {LIBRARY_FILE} beside it{}: \
         build it with `cargo build --release -p flexarm-fmi` and set {LIBRARY_ENV}=target/release/{LIBRARY_FILE} \
         (or copy it beside the flexarm binary)",
        dir.map(|d| format!(" ({})", d.display())).unwrap_or_default()
    )))
}

/// The angle files the scenario names (key, name as written), which the FMU
/// must carry in its resources.
fn referenced_files(scenario: &Scenario) -> Vec<(&'static str, String)> {
    let k = &scenario.experiment.controller;
    let mut out = Vec::new();
    if let Some(sv) = &k.servo {
        out.push(("controller.servo.reference", sv.reference.clone()));
    }
    if let Some(reference) = k.state_space.as_ref().and_then(|ss| ss.reference.clone()) {
        out.push(("controller.state_space.reference", reference));
    }
    out
}

/// Runs the command.
pub fn run(args: &Args) -> Result<(), CliError> {
    let part = Part::from(args.part);
    let (mut scenario, _) = super::load(&args.scenario)?;
    let dir = args.scenario.parent().map(Path::to_path_buf).unwrap_or_default();
    // The files the scenario names go into resources/ under their plain names
    // (the scenario is edited when it names them otherwise).
    let mut files = Vec::new();
    let mut edits = Vec::new();
    for (key, name) in referenced_files(&scenario) {
        let path = if Path::new(&name).is_absolute() { PathBuf::from(&name) } else { dir.join(&name) };
        let plain = Path::new(&name).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_else(|| name.clone());
        let bytes = std::fs::read(&path).map_err(|e| CliError::Input(format!("{}: key `{key}`: {}: {e}", args.scenario.display(), path.display())))?;
        if plain != name {
            edits.push((key.to_string(), toml::Value::String(plain.clone())));
        }
        files.push((plain, bytes));
    }
    if !edits.is_empty() {
        scenario = scenario.replace(&edits)?;
    }
    // The unit must build (the law, the period), as fmi2Instantiate will build it.
    check_unit(part, &scenario, &files)?;
    let model = scenario.model()?;
    let description = Description::new(part, &scenario, &model);
    let library = library()?;
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from(format!("{}-{}.fmu", scenario.file.name, part.name())));
    if output.exists() && !args.force {
        return Err(CliError::Input(format!("{}: exists (give --force to overwrite it)", output.display())));
    }
    let partial = PathBuf::from(format!("{}.partial", output.display()));
    let fail = |e: std::io::Error| CliError::Output(std::io::Error::other(format!("{}: {e}", partial.display())));
    let file = std::fs::File::create(&partial).map_err(fail)?;
    let meta = format!(
        "# Written by {}: the unit's part and GUID (checked at fmi2Instantiate).\npart = \"{}\"\nguid = \"{}\"\n",
        flexarm_fmi::description::GENERATION_TOOL,
        part.name(),
        description.guid
    );
    let xml = description.xml();
    let mut entries: Vec<(String, &[u8])> = vec![
        ("modelDescription.xml".into(), xml.as_bytes()),
        (format!("binaries/linux64/{}.so", part.model_identifier()), &library),
        ("resources/scenario.toml".into(), scenario.text.as_bytes()),
        ("resources/flexarm-fmu.toml".into(), meta.as_bytes()),
    ];
    for (name, bytes) in &files {
        entries.push((format!("resources/{name}"), bytes));
    }
    write_zip(file, &entries).map_err(fail)?;
    std::fs::rename(&partial, &output).map_err(fail)?;
    crate::output::note(&format!(
        "{}: the {} unit of {} (FMI 2.0 co-simulation, linux64, step {} s)",
        output.display(),
        part.name(),
        args.scenario.display(),
        description.step
    ));
    Ok(())
}

/// Builds the unit as the library will, from the scenario's text in a scratch
/// folder with its files: a scenario the unit cannot run is refused here.
fn check_unit(part: Part, scenario: &Scenario, files: &[(String, Vec<u8>)]) -> Result<(), CliError> {
    let dir = std::env::temp_dir().join(format!("flexarm-fmu-{}", std::process::id()));
    let result = (|| -> Result<(), String> {
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        for (name, bytes) in files {
            std::fs::write(dir.join(name), bytes).map_err(|e| e.to_string())?;
        }
        let path = dir.join("scenario.toml");
        std::fs::write(&path, &scenario.text).map_err(|e| e.to_string())?;
        let parsed = Scenario::load(&path).map_err(|e| e.to_string())?;
        Unit::new(part, parsed).map(|_| ())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    let name = scenario.path.as_deref().unwrap_or("the scenario");
    result.map_err(|e| CliError::Input(format!("{name}: cannot make a {} unit of it: {e}", part.name())))
}

/// Writes the archive: every entry deflated, with a fixed timestamp (the same
/// inputs give the same file); the shared library executable.
fn write_zip<W: Write + Seek>(out: W, entries: &[(String, &[u8])]) -> std::io::Result<()> {
    use zip::write::SimpleFileOptions;
    let mut zip = zip::ZipWriter::new(out);
    for (name, bytes) in entries {
        let mode = if name.ends_with(".so") { 0o755 } else { 0o644 };
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(mode);
        zip.start_file(name.as_str(), options).map_err(std::io::Error::other)?;
        zip.write_all(bytes)?;
    }
    zip.finish().map_err(std::io::Error::other)?;
    Ok(())
}
