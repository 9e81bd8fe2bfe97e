//! Packs the NetPocket FMUs: builds the release cdylibs, runs the description bins, writes
//! `dist/NetPocket.fmu` and `dist/AttitudeController.fmu` (modelDescription.xml,
//! `binaries/linux64/<modelIdentifier>.so`, documentation/index.html, resources/), then checks
//! each binary: every fmi2 function exported, nothing else exported, and the highest GLIBC
//! symbol version it needs.
//!
//! Usage: `cargo run -p netpocket-tools --release --bin pack [-- --out DIR] [--skip-build]`

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use netpocket_fmi::ffi::FMI2_FUNCTIONS;
use netpocket_fmi::ModelDescription;

/// One FMU to pack: its crate, the library file stem, the description bin.
struct FmuSpec {
    package: &'static str,
    lib_stem: &'static str,
    description_bin: &'static str,
}

const FMUS: [FmuSpec; 2] = [
    FmuSpec {
        package: "netpocket",
        lib_stem: "netpocket",
        description_bin: "netpocket-model-description",
    },
    FmuSpec {
        package: "attitude-controller",
        lib_stem: "attitude_controller",
        description_bin: "attitude-controller-model-description",
    },
];

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pack: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let mut out = None;
    let mut skip_build = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = Some(PathBuf::from(args.next().ok_or("--out needs a directory")?)),
            "--skip-build" => skip_build = true,
            "-h" | "--help" => {
                println!("pack [--out DIR] [--skip-build]");
                return Ok(());
            }
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .ok_or("no workspace root")?
        .to_path_buf();
    let out = out.unwrap_or_else(|| root.join("dist"));
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let release = target.join("release");
    if !skip_build {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(&root).args(["build", "--release"]);
        for f in &FMUS {
            cmd.args(["-p", f.package]);
        }
        let st = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
        if !st.success() {
            return Err(format!("cargo build --release failed ({st})"));
        }
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    for f in &FMUS {
        pack_one(f, &release, &out)?;
    }
    Ok(())
}

fn pack_one(f: &FmuSpec, release: &Path, out: &Path) -> Result<(), String> {
    let bin = release.join(f.description_bin);
    let o = Command::new(&bin).output().map_err(|e| {
        format!(
            "cannot run {}: {e} (build first or drop --skip-build)",
            bin.display()
        )
    })?;
    if !o.status.success() {
        return Err(format!(
            "{} failed: {}",
            bin.display(),
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    let xml =
        String::from_utf8(o.stdout).map_err(|_| format!("{} printed non-UTF-8", bin.display()))?;
    let d = ModelDescription::from_xml(&xml).map_err(|e| format!("{}: {e}", f.description_bin))?;
    let id = d.model_identifier().to_string();
    let so = release.join(format!("lib{}.so", f.lib_stem));
    let so_bytes = std::fs::read(&so).map_err(|e| format!("cannot read {}: {e}", so.display()))?;
    let glibc = check_symbols(&so)?;

    let path = out.join(format!("{}.fmu", d.model_name));
    let file = std::fs::File::create(&path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let mut add = |name: &str, bytes: &[u8]| -> Result<(), String> {
        zip.start_file(name, opts)
            .map_err(|e| format!("zip {name}: {e}"))?;
        zip.write_all(bytes).map_err(|e| format!("zip {name}: {e}"))
    };
    add("modelDescription.xml", xml.as_bytes())?;
    add(&format!("binaries/linux64/{id}.so"), &so_bytes)?;
    add("documentation/index.html", documentation(&d).as_bytes())?;
    add(
        "resources/README.txt",
        format!(
            "Resources of the {} FMU (none needed by this version).\n",
            d.model_name
        )
        .as_bytes(),
    )?;
    zip.finish().map_err(|e| format!("zip finish: {e}"))?;
    println!(
        "{}: {} variables, guid {}, {} bytes binary, exports the {} fmi2 functions only, needs GLIBC {}",
        path.display(),
        d.variables.len(),
        d.guid,
        so_bytes.len(),
        FMI2_FUNCTIONS.len(),
        glibc
    );
    Ok(())
}

/// Checks the exported symbols with `nm -D`; returns the highest GLIBC version needed.
fn check_symbols(so: &Path) -> Result<String, String> {
    let nm = |args: &[&str]| -> Result<String, String> {
        let o = Command::new("nm")
            .args(args)
            .arg(so)
            .output()
            .map_err(|e| format!("cannot run nm: {e}"))?;
        if !o.status.success() {
            return Err(format!(
                "nm {args:?} {} failed: {}",
                so.display(),
                String::from_utf8_lossy(&o.stderr)
            ));
        }
        Ok(String::from_utf8_lossy(&o.stdout).into_owned())
    };
    let defined = nm(&["-D", "--defined-only"])?;
    let names: Vec<&str> = defined
        .lines()
        .filter_map(|l| l.split_whitespace().nth(2))
        .map(|n| n.split('@').next().unwrap_or(n))
        .collect();
    let missing: Vec<&str> = FMI2_FUNCTIONS
        .iter()
        .copied()
        .filter(|f| !names.contains(f))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "{} does not export {}",
            so.display(),
            missing.join(", ")
        ));
    }
    let extra: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| !n.starts_with("fmi2"))
        .collect();
    if !extra.is_empty() {
        return Err(format!(
            "{} exports non-fmi2 symbols: {}",
            so.display(),
            extra.join(", ")
        ));
    }
    let all = nm(&["-D"])?;
    let mut best: Vec<u32> = Vec::new();
    for l in all.lines() {
        if let Some(v) = l.split("@GLIBC_").nth(1) {
            let v = v.trim_start_matches('@');
            let parts: Vec<u32> = v.split('.').filter_map(|p| p.trim().parse().ok()).collect();
            if parts > best {
                best = parts;
            }
        }
    }
    Ok(if best.is_empty() {
        "(none)".into()
    } else {
        best.iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join(".")
    })
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `documentation/index.html`: the description and a table of the variables.
fn documentation(d: &ModelDescription) -> String {
    let mut h = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{0}</title></head><body>\n<h1>{0}</h1>\n<p>{1}</p>\n<p>FMI 2.0, guid {2}, generated by {3}. Interfaces: {4}.</p>\n",
        esc(&d.model_name),
        esc(&d.description),
        esc(&d.guid),
        esc(&d.generation_tool),
        [d.co_simulation.as_ref().map(|_| "co-simulation"), d.model_exchange.as_ref().map(|_| "model exchange")]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .join(", ")
    );
    h.push_str("<table border=\"1\"><tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>start</th><th>unit</th><th>description</th></tr>\n");
    for v in &d.variables {
        let (start, unit) = match &v.attributes {
            netpocket_fmi::TypedAttributes::Real(a) => (
                a.start.map(|s| s.to_string()).unwrap_or_default(),
                a.unit.clone().unwrap_or_default(),
            ),
            netpocket_fmi::TypedAttributes::Integer(a) => (
                a.start.map(|s| s.to_string()).unwrap_or_default(),
                String::new(),
            ),
            netpocket_fmi::TypedAttributes::Boolean { start } => (
                start.map(|s| s.to_string()).unwrap_or_default(),
                String::new(),
            ),
            netpocket_fmi::TypedAttributes::String { start } => {
                (start.clone().unwrap_or_default(), String::new())
            }
        };
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            esc(&v.name),
            v.value_reference,
            v.var_type(),
            v.causality.as_str(),
            v.variability.as_str(),
            esc(&start),
            esc(&unit),
            esc(&v.description)
        ));
    }
    h.push_str("</table>\n</body></html>\n");
    h
}
