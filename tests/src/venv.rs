//! Python interpreters the tests provision themselves: a virtual environment under `target/`
//! with one package from PyPI, made once and reused (fails, not skips, when it cannot be had).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::bin;

/// Whether `python` imports `module` at a version starting with `version`.
pub fn has_module(python: &Path, module: &str, distribution: &str, version: &str) -> bool {
    let check =
        format!("import importlib.metadata as m, {module}; print(m.version('{distribution}'))");
    Command::new(python)
        .args(["-c", &check])
        .output()
        .is_ok_and(|o| {
            o.status.success() && String::from_utf8_lossy(&o.stdout).starts_with(version)
        })
}

fn run(what: &str, cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot {what} ({e}): is python3 installed?"));
    assert!(
        out.status.success(),
        "cannot {what}:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The python3 of `target/<name>`, created with `package` (pip's spec, e.g. `pin==4.1.0`)
/// installed when it does not yet import `module` at `version`.
pub fn python_venv(
    name: &str,
    package: &str,
    module: &str,
    distribution: &str,
    version: &str,
) -> PathBuf {
    // bin() is target/<profile>/<binary>: the environment lives beside the profiles.
    let target = bin("frictiond")
        .parent()
        .and_then(Path::parent)
        .expect("target/")
        .to_path_buf();
    let venv = target.join(name);
    let python = venv.join("bin/python3");
    if !has_module(&python, module, distribution, version) {
        run(
            "create a Python virtual environment",
            Command::new("python3")
                .args(["-m", "venv", "--clear"])
                .arg(&venv),
        );
        run(
            &format!("pip install {package}"),
            Command::new(&python).args(["-m", "pip", "install", "--quiet", package]),
        );
        assert!(
            has_module(&python, module, distribution, version),
            "{package} installed but {module} not importable"
        );
    }
    python
}
