//! The `.fmu` files (FMI 2.0 §2.3): a zip of `modelDescription.xml`, this library as
//! `binaries/linux64/<modelIdentifier>.so`, and the configuration folder as `resources/config`
//! (the plant, the controllers, the scenarios and their data), which the models read their
//! files from when a parameter names none.

use crate::{FmuError, Kind, describe};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why an FMU could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: {error}")]
    Zip {
        path: PathBuf,
        error: zip::result::ZipError,
    },
    #[error(transparent)]
    Model(#[from] FmuError),
}

/// The shared library's file name as cargo builds it.
pub const LIBRARY: &str = "libahc_fmu.so";

/// Writes `out/<model name>.fmu` for `kind`: `library` (the built [`LIBRARY`]) and the
/// configuration folder `config`. Returns the file written.
pub fn write_fmu(
    kind: Kind,
    library: &Path,
    config: &Path,
    out: &Path,
) -> Result<PathBuf, PackError> {
    let vars = kind.vars(config)?;
    let xml = describe::model_description(kind, &vars);
    let binary = read(library)?;
    std::fs::create_dir_all(out).map_err(|error| PackError::Io {
        path: out.to_path_buf(),
        error,
    })?;
    let file = out.join(format!("{}.fmu", kind.model_name()));
    let zip_err = |error| PackError::Zip {
        path: file.clone(),
        error,
    };
    let f = std::fs::File::create(&file).map_err(|error| PackError::Io {
        path: file.clone(),
        error,
    })?;
    let mut z = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let mut add = |name: &str, bytes: &[u8]| -> Result<(), PackError> {
        z.start_file(name, opts).map_err(zip_err)?;
        z.write_all(bytes).map_err(|error| PackError::Io {
            path: file.clone(),
            error,
        })
    };
    add("modelDescription.xml", xml.as_bytes())?;
    add(
        &format!("binaries/linux64/{}.so", kind.identifier()),
        &binary,
    )?;
    for (rel, path) in files_under(config)? {
        add(&format!("resources/config/{rel}"), &read(&path)?)?;
    }
    z.finish().map_err(zip_err)?;
    Ok(file)
}

fn read(path: &Path) -> Result<Vec<u8>, PackError> {
    std::fs::read(path).map_err(|error| PackError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// Every file under `root` as (its path relative to `root` with `/`, its path), sorted.
fn files_under(root: &Path) -> Result<Vec<(String, PathBuf)>, PackError> {
    let mut out = Vec::new();
    let mut dirs = vec![root.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        let entries = std::fs::read_dir(&dir).map_err(|error| PackError::Io {
            path: dir.clone(),
            error,
        })?;
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if let Ok(rel) = p.strip_prefix(root) {
                let rel: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.push((rel.join("/"), p));
            }
        }
    }
    out.sort();
    Ok(out)
}
