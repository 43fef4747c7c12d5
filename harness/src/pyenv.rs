//! The Python environment that settle's Python tools run in.
//!
//! The fmpy backend and checkers such as `tests/python/check_mcap.py` need the
//! packages pinned in `harness/python/requirements.txt`, which is built into the
//! binary. [`python`] returns the interpreter to run them with: `$SETTLE_PYTHON` when
//! it is set, otherwise the `bin/python` of a virtual environment ([`default_venv`]:
//! `$SETTLE_VENV`, the checkout's `.venv`, or one in the user's cache) that is created
//! on first use and re-created whenever the requirements change.
//!
//! The environment is built in a temporary sibling folder and renamed into place, so
//! several test processes may ask for it at once: each sees either no environment, an
//! old one, or a complete one, never a half-built one. A process that loses the race
//! uses the winner's environment and deletes its own.
//!
//! The folder belongs to settle: one without a matching `settle-requirements.txt`
//! stamp (including one made by hand) is deleted and replaced.
//!
//! Run tools as `.venv/bin/python -m …` or `.venv/bin/python script.py`: the scripts in
//! `.venv/bin/` (like `pip`) name the temporary folder in their `#!` line and do not
//! work after the rename.

use std::ffi::{OsStr, OsString};
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The pinned requirements, built in: the binary needs no checkout to make its
/// environment.
const REQUIREMENTS: &[u8] = include_bytes!("../python/requirements.txt");
/// Where the requirements come from, for messages.
const REQUIREMENTS_FILE: &str = "harness/python/requirements.txt";
/// The virtual environment's folder in a checkout.
const VENV: &str = ".venv";
/// The copy of the requirements file written into the venv after a successful install.
const STAMP: &str = "settle-requirements.txt";
/// How many lines of a failing command's output an error keeps.
const TAIL_LINES: usize = 40;

/// Serialises the environment check and build between the threads of one process
/// (separate processes are made safe by the rename, see [`install`]).
static BUILD_LOCK: Mutex<()> = Mutex::new(());
/// Makes temporary folder names unique within this process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Errors while finding or making the Python environment.
#[derive(Debug, thiserror::Error)]
pub enum PyEnvError {
    /// `$SETTLE_PYTHON` names an interpreter that does not exist.
    #[error(
        "SETTLE_PYTHON is set to `{}`, which does not exist: point it at a Python \
         interpreter that has the packages of harness/python/requirements.txt, or unset \
         it to use settle's own environment",
        path.display()
    )]
    SettlePythonMissing {
        /// The value of `$SETTLE_PYTHON`.
        path: PathBuf,
    },

    /// The base interpreter (to make the venv with) could not be started.
    #[error(
        "cannot run the base Python `{}` to create settle's environment: {source}; install Python 3 \
         (with its venv module) or set SETTLE_BASE_PYTHON to an interpreter, or set \
         SETTLE_PYTHON to one that already has the requirements",
        python.display()
    )]
    BasePython {
        /// The base interpreter tried: `$SETTLE_BASE_PYTHON` or `python3`.
        python: PathBuf,
        /// Why it could not be started.
        source: io::Error,
    },

    /// `python -m venv` failed.
    #[error(
        "`{} -m venv {}` failed ({status}); its last output:\n{output}\nInstall Python's \
         venv module (on Debian: apt-get install python3-venv) or set SETTLE_BASE_PYTHON \
         to an interpreter that has it",
        python.display(),
        dir.display()
    )]
    Venv {
        /// The base interpreter.
        python: PathBuf,
        /// The folder the venv was being made in.
        dir: PathBuf,
        /// How the command ended.
        status: String,
        /// The tail of its standard error (or output, when that was empty).
        output: String,
    },

    /// `pip install -r requirements.txt` failed.
    #[error(
        "`pip install -r {}` into a new environment failed ({status}); pip's last output:\n\
         {output}\nCheck that PyPI can be reached and that the pins in the requirements \
         file exist for this Python, then run again (the environment in use was not changed)",
        requirements.display()
    )]
    Pip {
        /// The requirements file.
        requirements: PathBuf,
        /// How pip ended.
        status: String,
        /// The tail of pip's standard error (or output, when that was empty).
        output: String,
    },

    /// A command could not be started for another reason than a missing base interpreter.
    #[error("cannot run `{}`: {source}", program.display())]
    Spawn {
        /// The program that could not be started.
        program: PathBuf,
        /// Why.
        source: io::Error,
    },

    /// A file-system operation on the environment's folders failed.
    #[error(
        "cannot {action} `{}`: {source}; check the permissions and free space of the \
         environment's folder, or delete the environment and its `.tmp-`/`.old-` siblings \
         and run again",
        path.display()
    )]
    Io {
        /// What was being done, e.g. "rename".
        action: &'static str,
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },

    /// The environment kept being replaced by other processes while this one installed its own.
    #[error(
        "could not put the new Python environment in place at `{}`: other processes kept \
         replacing it; run again",
        path.display()
    )]
    Contended {
        /// The environment's folder.
        path: PathBuf,
    },
}

/// The interpreter to use: `$SETTLE_PYTHON` if set (must exist; checked), else that
/// of the virtual environment in the folder `venv`, created on first use from the
/// built-in requirements.
///
/// A `$SETTLE_PYTHON` without a `/` is looked up on `PATH`; an empty one counts as
/// unset. The venv is up to date when `venv/settle-requirements.txt` (the copy written
/// after its install) equals the requirements byte for byte and `venv/bin/python`
/// exists; otherwise it is rebuilt with the base interpreter `$SETTLE_BASE_PYTHON` (or
/// `python3` on `PATH`) and `pip`, which needs the Python Package Index and takes about
/// a minute. Progress goes to standard error. Safe to call from many threads and
/// processes at once.
///
/// # Errors
///
/// [`PyEnvError::SettlePythonMissing`] when `$SETTLE_PYTHON` names no file; otherwise
/// when the base interpreter, `venv` or `pip` fail (with the tail of their output), or
/// the folders cannot be written or renamed.
pub fn python(venv: &Path) -> Result<PathBuf, PyEnvError> {
    match std::env::var_os("SETTLE_PYTHON") {
        Some(value) if !value.is_empty() => settle_python(&value),
        _ => ensure_venv(venv, REQUIREMENTS),
    }
}

/// Where settle's environment lives: `$SETTLE_VENV` if set; else the `.venv` of the
/// checkout this binary was built in, while that checkout is there; else
/// `settle/venv` in the user's cache (`$XDG_CACHE_HOME`, or `~/.cache`), so that a
/// binary copied elsewhere or installed with `cargo install` keeps its fmpy backend.
pub fn default_venv() -> PathBuf {
    if let Some(venv) = std::env::var_os("SETTLE_VENV").filter(|v| !v.is_empty()) {
        return PathBuf::from(venv);
    }
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    if checkout.join(REQUIREMENTS_FILE).is_file() {
        return checkout.join(VENV);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|home| Path::new(&home).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    cache.join("settle").join("venv")
}

/// Checks the value of `$SETTLE_PYTHON` and returns the interpreter it names.
fn settle_python(value: &OsStr) -> Result<PathBuf, PyEnvError> {
    let path = PathBuf::from(value);
    let is_bare_name = path.components().count() == 1 && !value.to_string_lossy().contains('/');
    if is_bare_name {
        if let Some(found) = find_on_path(value) {
            return Ok(found);
        }
    } else if path.is_file() {
        return Ok(path);
    }
    Err(PyEnvError::SettlePythonMissing { path })
}

/// The first file called `name` in the folders of `$PATH`.
fn find_on_path(name: &OsStr) -> Option<PathBuf> {
    let paths = std::env::var_os("PATH")?;
    std::env::split_paths(&paths)
        .map(|dir| dir.join(name))
        .find(|candidate| candidate.is_file())
}

/// The interpreter inside a virtual environment folder.
fn venv_python(venv: &Path) -> PathBuf {
    if cfg!(windows) {
        venv.join("Scripts").join("python.exe")
    } else {
        venv.join("bin").join("python")
    }
}

/// Whether the venv at `venv` was installed from exactly `requirements` and has its
/// interpreter.
fn is_up_to_date(venv: &Path, requirements: &[u8]) -> bool {
    venv_python(venv).is_file()
        && fs::read(venv.join(STAMP)).is_ok_and(|stamp| stamp == requirements)
}

/// Returns the interpreter of the venv in `venv`, building the venv from
/// `requirements` first if it is missing or stale.
fn ensure_venv(venv: &Path, requirements: &[u8]) -> Result<PathBuf, PyEnvError> {
    // Quick path, without the lock.
    if is_up_to_date(venv, requirements) {
        return Ok(venv_python(venv));
    }

    let _guard = BUILD_LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    // Another thread of this process may have built it while we waited.
    if is_up_to_date(venv, requirements) {
        return Ok(venv_python(venv));
    }

    let started = Instant::now();
    let why = if venv.exists() {
        format!("because {REQUIREMENTS_FILE} changed")
    } else {
        "(first use)".to_string()
    };
    eprintln!(
        "settle: making the Python environment in {} {why}, about a minute…",
        venv.display()
    );
    if let Some(parent) = venv.parent() {
        fs::create_dir_all(parent).map_err(|source| PyEnvError::Io {
            action: "create",
            path: parent.to_path_buf(),
            source,
        })?;
    }
    let tmp = unique_sibling(venv, "tmp");
    let built = build(&tmp, requirements).and_then(|()| install(venv, &tmp, requirements));
    if built.is_err() {
        let _ = fs::remove_dir_all(&tmp);
    }
    match built? {
        Installed::Ours => eprintln!(
            "settle: the Python environment in {} is ready ({:.0} s)",
            venv.display(),
            started.elapsed().as_secs_f64()
        ),
        Installed::Theirs => eprintln!(
            "settle: another process made {} meanwhile; using that one ({:.0} s)",
            venv.display(),
            started.elapsed().as_secs_f64()
        ),
    }
    sweep_leftovers(venv);
    Ok(venv_python(venv))
}

/// A fresh `<venv>.<kind>-<pid>-<n>` path beside `venv`.
fn unique_sibling(venv: &Path, kind: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    venv.with_file_name(format!(
        "{}.{kind}-{}-{n}",
        folder_name(venv),
        std::process::id()
    ))
}

/// The last part of the folder `venv`'s path.
fn folder_name(venv: &Path) -> String {
    venv.file_name()
        .map_or_else(|| VENV.to_string(), |n| n.to_string_lossy().into_owned())
}

/// Makes a venv in `dir` (which should not exist), installs the requirements into it and
/// writes the stamp.
fn build(dir: &Path, requirements: &[u8]) -> Result<(), PyEnvError> {
    if dir.exists() {
        fs::remove_dir_all(dir).map_err(|source| PyEnvError::Io {
            action: "remove the leftover folder",
            path: dir.to_path_buf(),
            source,
        })?;
    }

    let base = std::env::var_os("SETTLE_BASE_PYTHON")
        .filter(|value| !value.is_empty())
        .unwrap_or_else(|| OsString::from("python3"));
    let base = PathBuf::from(base);
    let output = Command::new(&base)
        .arg("-m")
        .arg("venv")
        .arg(dir)
        .stdin(Stdio::null())
        .output()
        .map_err(|source| PyEnvError::BasePython {
            python: base.clone(),
            source,
        })?;
    if !output.status.success() {
        return Err(PyEnvError::Venv {
            python: base,
            dir: dir.to_path_buf(),
            status: output.status.to_string(),
            output: output_tail(&output),
        });
    }

    let requirements_path = dir.join("requirements.txt");
    fs::write(&requirements_path, requirements).map_err(|source| PyEnvError::Io {
        action: "write",
        path: requirements_path.clone(),
        source,
    })?;
    let python = venv_python(dir);
    let output = Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "--no-input",
            "-r",
        ])
        .arg(&requirements_path)
        .stdin(Stdio::null())
        .output()
        .map_err(|source| PyEnvError::Spawn {
            program: python.clone(),
            source,
        })?;
    if !output.status.success() {
        return Err(PyEnvError::Pip {
            requirements: requirements_path,
            status: output.status.to_string(),
            output: output_tail(&output),
        });
    }

    // The stamp holds the bytes that were installed, even if the file changed meanwhile.
    let stamp = dir.join(STAMP);
    fs::write(&stamp, requirements).map_err(|source| PyEnvError::Io {
        action: "write",
        path: stamp,
        source,
    })
}

/// Who made the `.venv` that ended up in place.
#[derive(Debug, PartialEq, Eq)]
enum Installed {
    /// This process: the temporary folder was renamed to `.venv`.
    Ours,
    /// Another process, whose `.venv` was already up to date: the temporary folder was deleted.
    Theirs,
}

/// Puts the finished venv `tmp` in place as `venv`, replacing a stale one; if an
/// up-to-date one appears meanwhile, deletes `tmp` and keeps that one.
///
/// A rename of a folder onto an existing non-empty folder fails, so the stale one is
/// first renamed aside (to a unique `<venv>.old-…`) and deleted; both renames are
/// atomic, so other processes never see a partial environment.
fn install(venv: &Path, tmp: &Path, requirements: &[u8]) -> Result<Installed, PyEnvError> {
    for _attempt in 0..10 {
        if is_up_to_date(venv, requirements) {
            remove_quietly(tmp);
            return Ok(Installed::Theirs);
        }
        match fs::rename(tmp, venv) {
            Ok(()) => return Ok(Installed::Ours),
            Err(_) if venv.exists() => {
                // A stale environment (or one that just appeared): move it aside, then retry.
                let aside = unique_sibling(venv, "old");
                match fs::rename(venv, &aside) {
                    Ok(()) => remove_quietly(&aside),
                    // Someone else moved it first: look again.
                    Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                    Err(source) => {
                        return Err(PyEnvError::Io {
                            action: "move the old environment aside from",
                            path: venv.to_path_buf(),
                            source,
                        });
                    }
                }
            }
            Err(source) => {
                return Err(PyEnvError::Io {
                    action: "rename into place the new environment",
                    path: tmp.to_path_buf(),
                    source,
                });
            }
        }
    }
    Err(PyEnvError::Contended {
        path: venv.to_path_buf(),
    })
}

/// Deletes a folder, ignoring errors (it is only disk space if this fails).
fn remove_quietly(dir: &Path) {
    let _ = fs::remove_dir_all(dir);
}

/// Deletes the `<venv>.old-*` folders beside `venv` and the `<venv>.tmp-<pid>-*` folders
/// of processes that are gone (on systems with `/proc`), left behind by killed runs.
fn sweep_leftovers(venv: &Path) {
    let Some(Ok(entries)) = venv.parent().map(fs::read_dir) else {
        return;
    };
    let (old, tmp) = (
        format!("{}.old-", folder_name(venv)),
        format!("{}.tmp-", folder_name(venv)),
    );
    let have_proc = Path::new("/proc/self").exists();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let stale = if name.starts_with(&old) {
            true
        } else if let Some(rest) = name.strip_prefix(&tmp) {
            let pid = rest.split('-').next().unwrap_or("");
            have_proc
                && !pid.is_empty()
                && pid.bytes().all(|b| b.is_ascii_digit())
                && !Path::new("/proc").join(pid).exists()
        } else {
            false
        };
        if stale {
            remove_quietly(&entry.path());
        }
    }
}

/// The last [`TAIL_LINES`] lines of a command's standard error, or of its standard
/// output when the error stream was empty.
fn output_tail(output: &Output) -> String {
    let stderr = String::from_utf8_lossy(&output.stderr);
    let text = if stderr.trim().is_empty() {
        String::from_utf8_lossy(&output.stdout)
    } else {
        stderr
    };
    tail(&text, TAIL_LINES)
}

/// The last `lines` lines of `text`, with a note of how many were left out.
fn tail(text: &str, lines: usize) -> String {
    let all: Vec<&str> = text.trim_end().lines().collect();
    let skip = all.len().saturating_sub(lines);
    let kept = all[skip..].join("\n");
    if skip > 0 {
        format!("[… {skip} earlier lines]\n{kept}")
    } else {
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REQS: &[u8] = b"# test\nmcap==1.6.0\n";

    /// A fake venv folder: an empty `bin/python` file and, optionally, a stamp.
    fn fake_venv(dir: &Path, stamp: Option<&[u8]>) {
        let python = venv_python(dir);
        fs::create_dir_all(python.parent().unwrap()).unwrap();
        fs::write(&python, b"").unwrap();
        if let Some(stamp) = stamp {
            fs::write(dir.join(STAMP), stamp).unwrap();
        }
    }

    #[test]
    fn up_to_date_needs_an_equal_stamp_and_the_interpreter() {
        let root = tempfile::tempdir().unwrap();
        let venv = root.path().join(VENV);
        assert!(!is_up_to_date(&venv, REQS), "no folder at all");

        fake_venv(&venv, None);
        assert!(!is_up_to_date(&venv, REQS), "no stamp");

        fs::write(venv.join(STAMP), REQS).unwrap();
        assert!(is_up_to_date(&venv, REQS));

        fs::write(venv.join(STAMP), b"# test\nmcap==1.6.0").unwrap();
        assert!(
            !is_up_to_date(&venv, REQS),
            "stamp differs by a final newline"
        );

        fs::write(venv.join(STAMP), REQS).unwrap();
        fs::remove_file(venv_python(&venv)).unwrap();
        assert!(!is_up_to_date(&venv, REQS), "no interpreter");
    }

    #[test]
    fn up_to_date_venv_is_used_without_building() {
        let root = tempfile::tempdir().unwrap();
        let venv = root.path().join("somewhere/venv");
        fake_venv(&venv, Some(REQS));
        assert_eq!(ensure_venv(&venv, REQS).unwrap(), venv_python(&venv));
    }

    #[test]
    fn the_built_in_requirements_are_the_files() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/requirements.txt");
        assert_eq!(fs::read(file).unwrap(), REQUIREMENTS);
    }

    #[test]
    fn settle_python_pointing_to_a_missing_file_is_an_error() {
        let root = tempfile::tempdir().unwrap();
        let missing = root.path().join("no-such-python");
        let err = settle_python(missing.as_os_str()).unwrap_err();
        match &err {
            PyEnvError::SettlePythonMissing { path } => assert_eq!(path, &missing),
            other => panic!("unexpected error {other:?}"),
        }
        let text = err.to_string();
        assert!(
            text.contains("SETTLE_PYTHON") && text.contains("no-such-python"),
            "{text}"
        );

        let err = settle_python(OsStr::new("settle-no-such-python-anywhere")).unwrap_err();
        assert!(
            matches!(err, PyEnvError::SettlePythonMissing { .. }),
            "{err:?}"
        );
    }

    #[test]
    fn settle_python_pointing_to_a_file_is_used() {
        let root = tempfile::tempdir().unwrap();
        let python = root.path().join("python");
        fs::write(&python, b"").unwrap();
        assert_eq!(settle_python(python.as_os_str()).unwrap(), python);
    }

    #[test]
    fn install_renames_into_place() {
        let root = tempfile::tempdir().unwrap();
        let tmp = unique_sibling(&root.path().join(VENV), "tmp");
        fake_venv(&tmp, Some(REQS));
        assert_eq!(
            install(&root.path().join(VENV), &tmp, REQS).unwrap(),
            Installed::Ours
        );
        assert!(!tmp.exists());
        assert!(is_up_to_date(&root.path().join(VENV), REQS));
    }

    #[test]
    fn install_replaces_a_stale_venv() {
        let root = tempfile::tempdir().unwrap();
        let venv = root.path().join(VENV);
        fake_venv(&venv, Some(b"old requirements"));
        fs::write(venv.join("marker"), b"old").unwrap();
        let tmp = unique_sibling(&venv, "tmp");
        fake_venv(&tmp, Some(REQS));
        assert_eq!(install(&venv, &tmp, REQS).unwrap(), Installed::Ours);
        assert!(is_up_to_date(&venv, REQS));
        assert!(!venv.join("marker").exists());
        let names: Vec<_> = fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [OsString::from(VENV)], "the old one is gone");
    }

    #[test]
    fn install_keeps_an_up_to_date_venv_made_by_another_process() {
        let root = tempfile::tempdir().unwrap();
        let venv = root.path().join(VENV);
        fake_venv(&venv, Some(REQS));
        fs::write(venv.join("marker"), b"theirs").unwrap();
        let tmp = unique_sibling(&venv, "tmp");
        fake_venv(&tmp, Some(REQS));
        assert_eq!(install(&venv, &tmp, REQS).unwrap(), Installed::Theirs);
        assert!(!tmp.exists(), "ours is deleted");
        assert!(venv.join("marker").exists(), "theirs is kept");
    }

    #[test]
    fn sweep_removes_only_leftovers() {
        let root = tempfile::tempdir().unwrap();
        let keep = [
            VENV.to_string(),
            format!("{VENV}.tmp-{}-0", std::process::id()),
            "other".into(),
        ];
        for name in &keep {
            fs::create_dir(root.path().join(name)).unwrap();
        }
        fs::create_dir(root.path().join(".venv.old-1-2")).unwrap();
        // No process has this id (Linux's pid_max is at most 2^22).
        let dead = root.path().join(".venv.tmp-99999999-0");
        fs::create_dir(&dead).unwrap();
        if !Path::new("/proc/self").exists() {
            fs::remove_dir(&dead).unwrap();
        }
        sweep_leftovers(&root.path().join(VENV));
        let mut names: Vec<_> = fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        let mut expected = keep.to_vec();
        expected.sort();
        assert_eq!(names, expected);
    }

    #[test]
    fn tail_keeps_the_last_lines() {
        let text = (1..=50)
            .map(|i| format!("line {i}"))
            .collect::<Vec<_>>()
            .join("\n");
        let t = tail(&text, 3);
        assert_eq!(t, "[… 47 earlier lines]\nline 48\nline 49\nline 50");
        assert_eq!(tail("one\ntwo\n", 3), "one\ntwo");
    }
}
