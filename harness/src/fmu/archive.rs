//! The FMU archive: a zip read as untrusted input.
//!
//! Every entry's path must stay inside the folder it is unpacked into: an
//! absolute path, a `..` component or a symbolic link is refused before
//! anything is written (no zip-slip). Entry count and total size are
//! bounded, so a zip bomb stops at [`MAX_UNPACKED_BYTES`].

use std::fs;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

use super::FmuError;
use super::description::{MAX_XML_BYTES, ModelDescription};

/// Largest number of entries in an FMU.
pub const MAX_ENTRIES: usize = 10_000;
/// Largest total size of an unpacked FMU (bytes).
pub const MAX_UNPACKED_BYTES: u64 = 1 << 30;

/// How large an archive may be.
#[derive(Debug, Clone, Copy)]
struct Limits {
    /// Entries.
    entries: usize,
    /// Bytes unpacked, all entries together.
    unpacked_bytes: u64,
}

/// The limits every FMU is read within.
const LIMITS: Limits = Limits {
    entries: MAX_ENTRIES,
    unpacked_bytes: MAX_UNPACKED_BYTES,
};
/// The bytes a `file:` URI's path percent-encodes: all but the unreserved
/// characters of RFC 3986 and the path separator.
const URI_PATH: &percent_encoding::AsciiSet = &percent_encoding::NON_ALPHANUMERIC
    .remove(b'/')
    .remove(b'-')
    .remove(b'.')
    .remove(b'_')
    .remove(b'~');

/// An FMU unpacked into a temporary folder, removed on drop.
#[derive(Debug)]
pub struct Unpacked {
    dir: tempfile::TempDir,
    /// Its model description.
    pub description: ModelDescription,
}

impl Unpacked {
    /// The unpacked folder.
    pub fn root(&self) -> &Path {
        self.dir.path()
    }

    /// `binaries/<platform>/<modelIdentifier>.so` (`linux64` in FMI 2.0,
    /// `x86_64-linux` in FMI 3.0), or why there is none.
    pub fn binary(&self, fmu: &Path) -> Result<PathBuf, FmuError> {
        let name = format!("{}.so", self.description.model_identifier);
        let platform = self.description.version.platform();
        let path = self.root().join("binaries").join(platform).join(&name);
        if path.is_file() {
            return Ok(path);
        }
        let platforms = fs::read_dir(self.root().join("binaries"))
            .map(|dirs| {
                dirs.filter_map(|d| d.ok().map(|d| d.file_name().to_string_lossy().into_owned()))
                    .collect::<Vec<_>>()
            })
            .unwrap_or_default();
        Err(FmuError::MissingBinary {
            file: fmu.to_path_buf(),
            expected: format!("binaries/{platform}/{name}"),
            platforms,
        })
    }

    /// The `resources` folder as the `file:` URI `fmi2Instantiate` takes,
    /// percent-encoded (RFC 3986: every byte of the path but the
    /// unreserved characters and `/`), so that a folder whose name holds
    /// `%`, a space or non-ASCII bytes reaches the FMU as it is.
    pub fn resources_uri(&self) -> String {
        folder_uri(&self.root().join("resources"))
    }

    /// The `resources` folder as the path `fmi3Instantiate*` takes: a
    /// plain file-system path ending in the separator (FMI 3.0 §2.3.1).
    pub fn resources_path(&self) -> PathBuf {
        let mut path = self.root().join("resources").into_os_string();
        path.push("/");
        PathBuf::from(path)
    }
}

/// The folder `dir` as a percent-encoded `file:` URI ending in `/`.
fn folder_uri(dir: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let encoded = percent_encoding::percent_encode(dir.as_os_str().as_bytes(), URI_PATH);
    format!("file://{encoded}/")
}

/// Reads only `modelDescription.xml` of the FMU at `fmu`.
///
/// # Errors
///
/// When the file is not a zip, has no (or a too large) model description,
/// or the description is invalid.
pub fn read_description(fmu: &Path) -> Result<ModelDescription, FmuError> {
    description_in(fmu, &mut open(fmu)?)
}

/// The model description in the opened archive `zip` of `fmu`.
fn description_in(
    fmu: &Path,
    zip: &mut zip::ZipArchive<fs::File>,
) -> Result<ModelDescription, FmuError> {
    let mut entry = zip
        .by_name("modelDescription.xml")
        .map_err(|_| archive_error(fmu, "no modelDescription.xml at the archive's root"))?;
    if entry.size() > MAX_XML_BYTES {
        return Err(archive_error(
            fmu,
            &format!(
                "modelDescription.xml has {} bytes, more than {MAX_XML_BYTES}",
                entry.size()
            ),
        ));
    }
    let mut text = String::new();
    entry
        .by_ref()
        .take(MAX_XML_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| archive_error(fmu, &format!("modelDescription.xml: {e}")))?;
    ModelDescription::parse(&text).map_err(|source| FmuError::Description {
        file: fmu.to_path_buf(),
        source,
    })
}

/// Checks, without unpacking, that the FMU at `fmu`, described by
/// `description`, has the binary this platform loads,
/// `binaries/<platform>/<modelIdentifier>.so`; the error lists the
/// platforms it has binaries for.
///
/// # Errors
///
/// [`FmuError::MissingBinary`], or when the file is not a zip.
pub fn check_binary(fmu: &Path, description: &ModelDescription) -> Result<(), FmuError> {
    let zip = open(fmu)?;
    let names: Vec<String> = zip
        .file_names()
        .filter_map(|name| name.ok().map(|n| n.into_owned()))
        .collect();
    let expected = format!(
        "binaries/{}/{}.so",
        description.version.platform(),
        description.model_identifier
    );
    if names.contains(&expected) {
        return Ok(());
    }
    let mut platforms: Vec<String> = names
        .iter()
        .filter_map(|name| {
            let rest = name.strip_prefix("binaries/")?;
            let (platform, file) = rest.split_once('/')?;
            (!file.is_empty()).then(|| platform.to_string())
        })
        .collect();
    platforms.sort();
    platforms.dedup();
    Err(FmuError::MissingBinary {
        file: fmu.to_path_buf(),
        expected,
        platforms,
    })
}

/// Checks every entry of the FMU at `fmu` without unpacking it: what a
/// host that unpacks by itself (fmpy, whose `zipfile` would quietly drop a
/// `..` rather than refuse the archive) is given only after.
///
/// # Errors
///
/// As [`unpack`].
pub fn check(fmu: &Path) -> Result<(), FmuError> {
    let mut zip = open(fmu)?;
    description_in(fmu, &mut zip)?;
    entries(fmu, &mut zip, &LIMITS).map(|_| ())
}

/// The checked relative path of every entry, the archive within `limits`.
fn entries(
    fmu: &Path,
    zip: &mut zip::ZipArchive<fs::File>,
    limits: &Limits,
) -> Result<Vec<PathBuf>, FmuError> {
    if zip.len() > limits.entries {
        return Err(archive_error(
            fmu,
            &format!("{} entries, more than {}", zip.len(), limits.entries),
        ));
    }
    let mut declared = 0u64;
    let targets = (0..zip.len())
        .map(|i| {
            let target = checked_entry(fmu, zip, i)?;
            declared = declared.saturating_add(zip.by_index(i).map_or(0, |e| e.size()));
            Ok(target)
        })
        .collect::<Result<Vec<_>, _>>()?;
    if declared > limits.unpacked_bytes {
        return Err(archive_error(
            fmu,
            &format!(
                "unpacks to {declared} bytes, more than {}",
                limits.unpacked_bytes
            ),
        ));
    }
    Ok(targets)
}

/// Unpacks the FMU at `fmu` into a new temporary folder, checking every
/// entry first.
///
/// # Errors
///
/// When an entry's path is absolute, has `..` or is a link, the archive
/// has more than [`MAX_ENTRIES`] entries or unpacks to more than
/// [`MAX_UNPACKED_BYTES`], or anything [`read_description`] refuses.
pub fn unpack(fmu: &Path) -> Result<Unpacked, FmuError> {
    unpack_within(fmu, &LIMITS)
}

/// [`unpack`] within `limits`.
fn unpack_within(fmu: &Path, limits: &Limits) -> Result<Unpacked, FmuError> {
    let mut zip = open(fmu)?;
    let description = description_in(fmu, &mut zip)?;
    let targets = entries(fmu, &mut zip, limits)?;
    let dir = tempfile::Builder::new()
        .prefix("settle-fmu-")
        .tempdir()
        .map_err(|e| archive_error(fmu, &format!("cannot make a temporary folder: {e}")))?;
    let mut budget = limits.unpacked_bytes;
    for (i, target) in targets.into_iter().enumerate() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| archive_error(fmu, &e.to_string()))?;
        let path = dir.path().join(&target);
        let written = if entry.is_dir() {
            fs::create_dir_all(&path).map(|()| 0)
        } else {
            write_entry(&mut entry, &path, budget)
        }
        .map_err(|e| archive_error(fmu, &format!("unpacking {}: {e}", target.display())))?;
        budget -= written;
    }
    Ok(Unpacked { dir, description })
}

/// The relative path entry `i` unpacks to, if it is safe.
fn checked_entry(
    fmu: &Path,
    zip: &mut zip::ZipArchive<fs::File>,
    i: usize,
) -> Result<PathBuf, FmuError> {
    let entry = zip
        .by_index(i)
        .map_err(|e| archive_error(fmu, &e.to_string()))?;
    let name = entry.name().map(|n| n.into_owned()).unwrap_or_default();
    if entry.is_symlink() {
        return Err(archive_error(
            fmu,
            &format!("entry \"{name}\" is a symbolic link; links are not unpacked"),
        ));
    }
    // The zip crate's `enclosed_name` strips a leading root rather than
    // refusing it: absolute paths are refused here first.
    let absolute = name.starts_with(['/', '\\']) || name.as_bytes().get(1) == Some(&b':');
    let outside = |why: &str| {
        archive_error(
            fmu,
            &format!(
                "entry \"{name}\" would land outside the FMU's folder ({why}); \
                 entries must be relative paths inside it"
            ),
        )
    };
    if absolute {
        return Err(outside("an absolute path"));
    }
    entry
        .enclosed_name()
        .ok_or_else(|| outside("a `..` that climbs out of it"))
}

/// Copies one file entry to `path`, at most `budget` bytes.
fn write_entry(entry: &mut impl Read, path: &Path, budget: u64) -> io::Result<u64> {
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent)?;
    }
    let mut file = fs::File::create(path)?;
    let written = io::copy(&mut entry.take(budget + 1), &mut file)?;
    if written > budget {
        return Err(io::Error::other(format!(
            "it unpacks to more than the {budget} bytes left of the FMU's limit"
        )));
    }
    Ok(written)
}

fn open(fmu: &Path) -> Result<zip::ZipArchive<fs::File>, FmuError> {
    let file = fs::File::open(fmu).map_err(|e| archive_error(fmu, &e.to_string()))?;
    zip::ZipArchive::new(file).map_err(|e| archive_error(fmu, &format!("not a zip archive: {e}")))
}

fn archive_error(fmu: &Path, reason: &str) -> FmuError {
    FmuError::Archive {
        file: fmu.to_path_buf(),
        reason: reason.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use zip::write::SimpleFileOptions;

    use super::*;

    const DESCRIPTION: &str = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">
<CoSimulation modelIdentifier="m"/></fmiModelDescription>"#;

    /// An FMU at `dir/x.fmu` of `entries` (name, content).
    fn fmu(dir: &Path, entries: &[(&str, &[u8])]) -> PathBuf {
        let path = dir.join("x.fmu");
        let mut zip = zip::ZipWriter::new(fs::File::create(&path).unwrap());
        for (name, content) in entries {
            zip.start_file(*name, SimpleFileOptions::default()).unwrap();
            zip.write_all(content).unwrap();
        }
        zip.finish().unwrap();
        path
    }

    #[test]
    fn unpacks_a_well_formed_fmu() {
        let dir = tempfile::tempdir().unwrap();
        let path = fmu(
            dir.path(),
            &[
                ("modelDescription.xml", DESCRIPTION.as_bytes()),
                ("binaries/linux64/m.so", b"ELF"),
                ("resources/plant.toml", b"[plant]"),
            ],
        );
        let unpacked = unpack(&path).unwrap();
        let binary = unpacked.binary(&path).unwrap();
        assert_eq!(fs::read(binary).unwrap(), b"ELF");
        let uri = unpacked.resources_uri();
        assert_eq!(
            uri,
            format!("file://{}/resources/", unpacked.root().display())
        );
        let root = unpacked.root().to_path_buf();
        drop(unpacked);
        assert!(!root.exists(), "the temporary folder is removed");
    }

    #[test]
    fn a_folder_uri_percent_encodes_all_but_the_unreserved_characters() {
        assert_eq!(
            folder_uri(Path::new("/tmp/a%b c/é/x-y_z.~1")),
            "file:///tmp/a%25b%20c/%C3%A9/x-y_z.~1/"
        );
    }

    #[test]
    fn refuses_paths_that_leave_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        for evil in ["../evil.so", "binaries/../../evil", "/etc/evil"] {
            let path = fmu(
                dir.path(),
                &[
                    ("modelDescription.xml", DESCRIPTION.as_bytes()),
                    (evil, b"x"),
                ],
            );
            let err = unpack(&path).unwrap_err().to_string();
            assert!(err.contains(evil) && err.contains("outside"), "{err}");
        }
        assert!(!dir.path().parent().unwrap().join("evil.so").exists());
    }

    /// An FMU whose model description comes with `extra` entries.
    fn fmu_with(dir: &Path, extra: &[(&str, &[u8])]) -> PathBuf {
        let mut entries = vec![("modelDescription.xml", DESCRIPTION.as_bytes())];
        entries.extend_from_slice(extra);
        fmu(dir, &entries)
    }

    #[test]
    fn the_binary_check_reads_the_entries_and_lists_the_platforms_there_are() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = fmu_with(
            dir.path(),
            &[
                ("binaries/win64/m.dll", b"MZ"),
                ("binaries/darwin64/m.dylib", b"x"),
                ("binaries/win64/helper.dll", b"MZ"),
            ],
        );
        let description = read_description(&elsewhere).unwrap();
        let err = check_binary(&elsewhere, &description)
            .unwrap_err()
            .to_string();
        assert!(
            err.ends_with(
                "binaries/linux64/m.so is missing (the FMU has binaries for: darwin64, win64)"
            ),
            "{err}"
        );
        let here = fmu_with(dir.path(), &[("binaries/linux64/m.so", b"ELF")]);
        assert!(check_binary(&here, &description).is_ok());
        let other = ModelDescription {
            model_identifier: "other".into(),
            ..description.clone()
        };
        assert!(check_binary(&here, &other).is_err());
        // FMI 3.0 names the platform by its tuple.
        let fmi3 = ModelDescription {
            version: crate::fmu::description::FmiVersion::Fmi3,
            ..description
        };
        let err = check_binary(&here, &fmi3).unwrap_err().to_string();
        assert!(
            err.ends_with(
                "binaries/x86_64-linux/m.so is missing (the FMU has binaries for: linux64)"
            ),
            "{err}"
        );
    }

    #[test]
    fn refuses_more_entries_than_its_limit() {
        let dir = tempfile::tempdir().unwrap();
        let names: Vec<String> = (0..MAX_ENTRIES).map(|k| format!("resources/{k}")).collect();
        let extra: Vec<(&str, &[u8])> = names.iter().map(|n| (n.as_str(), &b""[..])).collect();
        let path = fmu_with(dir.path(), &extra);
        let err = unpack(&path).unwrap_err().to_string();
        assert!(err.contains("10001 entries, more than 10000"), "{err}");
        assert!(check(&path).is_err());
        // One fewer is an FMU like any other.
        let path = fmu_with(dir.path(), &extra[1..]);
        assert!(unpack(&path).is_ok());
    }

    #[test]
    fn a_zip_bomb_stops_at_the_unpacked_limit() {
        // 64 MiB of zeros deflate to some 64 kB: refused for what it would
        // unpack to against a limit of 1 MiB, before anything is written.
        let dir = tempfile::tempdir().unwrap();
        let zeros = vec![0u8; 64 << 20];
        let path = fmu_with(dir.path(), &[("resources/bomb", &zeros)]);
        assert!(fs::metadata(&path).unwrap().len() < 1 << 20);
        let limits = Limits {
            entries: MAX_ENTRIES,
            unpacked_bytes: 1 << 20,
        };
        let err = unpack_within(&path, &limits).unwrap_err().to_string();
        assert!(
            err.contains(&format!(
                "unpacks to {} bytes, more than 1048576",
                (64u64 << 20) + DESCRIPTION.len() as u64
            )),
            "{err}"
        );
        // An entry that inflates past what its header declares is cut at
        // the budget all the same.
        let sink = dir.path().join("cut");
        let error = write_entry(&mut &zeros[..], &sink, 1000).unwrap_err();
        assert!(
            error.to_string().contains("more than the 1000 bytes left"),
            "{error}"
        );
        assert_eq!(fs::metadata(&sink).unwrap().len(), 1001);
    }

    #[test]
    fn refuses_a_model_description_larger_than_its_limit() {
        let dir = tempfile::tempdir().unwrap();
        let big = vec![b' '; MAX_XML_BYTES as usize + 1];
        let path = fmu(dir.path(), &[("modelDescription.xml", &big)]);
        let err = read_description(&path).unwrap_err().to_string();
        assert!(
            err.contains(&format!(
                "modelDescription.xml has {} bytes, more than {MAX_XML_BYTES}",
                MAX_XML_BYTES + 1
            )),
            "{err}"
        );
    }

    #[test]
    fn refuses_links() {
        let dir = tempfile::tempdir().unwrap();
        let path = fmu(
            dir.path(),
            &[("modelDescription.xml", DESCRIPTION.as_bytes())],
        );
        let mut zip = zip::ZipWriter::new_append(
            fs::File::options()
                .read(true)
                .write(true)
                .open(&path)
                .unwrap(),
        )
        .unwrap();
        zip.add_symlink("resources", "/etc", SimpleFileOptions::default())
            .unwrap();
        zip.finish().unwrap();
        let err = unpack(&path).unwrap_err().to_string();
        assert!(err.contains("symbolic link"), "{err}");
    }

    #[test]
    fn names_the_missing_binary_and_the_platforms_there_are() {
        let dir = tempfile::tempdir().unwrap();
        let path = fmu(
            dir.path(),
            &[
                ("modelDescription.xml", DESCRIPTION.as_bytes()),
                ("binaries/win64/m.dll", b"MZ"),
            ],
        );
        let err = unpack(&path)
            .unwrap()
            .binary(&path)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("binaries/linux64/m.so") && err.contains("win64"),
            "{err}"
        );
    }

    #[test]
    fn refuses_what_is_not_an_fmu() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.fmu");
        fs::write(&path, b"not a zip").unwrap();
        assert!(unpack(&path).unwrap_err().to_string().contains("not a zip"));
        let path = fmu(dir.path(), &[("other.xml", b"<a/>")]);
        assert!(
            unpack(&path)
                .unwrap_err()
                .to_string()
                .contains("modelDescription.xml")
        );
    }
}
