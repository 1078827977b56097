//! Reading, parsing (errors name the full key path) and validating a configuration.

use std::path::{Path, PathBuf};

use super::resolve::RobotSource;
use super::rules::{self, ConfigIssue};
use crate::robot::RobotModel;

use super::*;

/// A configuration that passed every rule, with the robot model derived from it.
#[derive(Debug, Clone)]
pub struct ValidConfig {
    /// The configuration as written (after command-line overrides).
    pub config: Config,
    /// The robot model derived from `config.robot`.
    pub model: RobotModel,
    /// beta of K_T = beta K (eq. (45)), from `controller.beta` or `controller.k_t`.
    pub beta: f64,
    /// Where the arm came from (URDF or DH table), its joint names and what the URDF filled in.
    pub robot: RobotSource,
    /// Accepted but questionable settings.
    pub warnings: Vec<ConfigIssue>,
}

/// Why a configuration could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or does not fit the schema.
    #[error("{key}: {message}{}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    Parse {
        /// Dotted key the error was found at (`(file)` when unknown).
        key: String,
        /// Line of the error, 1-based.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// One or more rules are broken.
    #[error("{}", .0.iter().map(|i| i.to_string()).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<ConfigIssue>),
}

impl ConfigError {
    /// Every problem, one per line, each naming its key.
    pub fn messages(&self) -> Vec<String> {
        match self {
            ConfigError::Invalid(issues) => issues.iter().map(|i| i.to_string()).collect(),
            other => vec![other.to_string()],
        }
    }
}

/// Reads, parses and validates a configuration file.
pub fn load(path: &Path) -> Result<ValidConfig, ConfigError> {
    validate(read(path)?)
}

/// Reads and parses a configuration file without validating it (to apply command-line
/// overrides first).
pub fn read(path: &Path) -> Result<Config, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut config = from_toml(&text)?;
    super::resolve::resolve_paths(&mut config, path);
    Ok(config)
}

/// Parses configuration text without validating it; errors name the full key path
/// (`robot.coupled_pairs[2][1]`) where the schema knows it.
pub fn from_toml(text: &str) -> Result<Config, ConfigError> {
    let de = toml::Deserializer::parse(text).map_err(|e| parse_error(text, &e, None))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let known = !path.is_empty() && path != ".";
        parse_error(text, e.inner(), known.then_some(path))
    })
}

/// Parses and validates configuration text (a relative `robot.urdf` is relative to the working
/// directory).
pub fn parse(text: &str) -> Result<ValidConfig, ConfigError> {
    validate(from_toml(text)?)
}

/// Validates a parsed configuration (also after command-line overrides).
pub fn validate(mut config: Config) -> Result<ValidConfig, ConfigError> {
    let (arm, mut issues) = super::resolve::resolve(&mut config);
    let (chain, robot) = arm.unzip();
    let (derived, more, warnings) = rules::check(&config, chain);
    issues.extend(more);
    match derived.zip(robot) {
        Some(((model, beta), robot)) if issues.is_empty() => Ok(ValidConfig {
            config,
            model,
            beta,
            robot,
            warnings,
        }),
        _ => Err(ConfigError::Invalid(issues)),
    }
}

fn parse_error(text: &str, e: &toml::de::Error, path: Option<String>) -> ConfigError {
    let message = e.message().trim().to_string();
    let Some(span) = e.span() else {
        return ConfigError::Parse {
            key: path.unwrap_or_else(|| "(file)".into()),
            line: None,
            message,
        };
    };
    let mut start = span.start.min(text.len());
    // An unclosed array is reported where the next key starts: blame the unclosed one.
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_starts: Vec<usize> = std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .take_while(|&s| s < line_start)
        .collect();
    let prev = line_starts
        .iter()
        .rev()
        .map(|&off| (off, text[off..].lines().next().unwrap_or("")))
        .find(|(_, l)| !l.trim().is_empty() && !l.trim().starts_with('#'));
    if let Some((off, prev)) = prev {
        if prev.contains('=') && prev.matches('[').count() > prev.matches(']').count() {
            start = off;
        }
    }
    let line = text[..start].matches('\n').count() + 1;
    ConfigError::Parse {
        key: path
            .or_else(|| key_at(text, start))
            .unwrap_or_else(|| "(file)".into()),
        line: Some(line),
        message,
    }
}

/// The dotted key of the `key = value` line (or table header) containing byte `pos`.
fn key_at(text: &str, pos: usize) -> Option<String> {
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let header = |l: &str| {
        let l = l.trim();
        l.starts_with('[').then(|| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        })
    };
    if let Some(h) = header(line) {
        return Some(h);
    }
    let key = line.split('=').next()?.trim();
    if key.is_empty() || key.starts_with('#') {
        return None;
    }
    let table = text[..line_start].lines().rev().find_map(header);
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[test]
    fn a_wrong_value_inside_a_multi_line_array_is_named_by_its_full_path() {
        let mut text = include_str!("../../../../config/dlr-medical.toml").to_string();
        text = text.replace(
            "coupled_pairs = [[2, 3], [4, 5], [6, 7]]",
            "coupled_pairs = [\n  [2, 3],\n  [4, -1.0],\n  [6, 7],\n]",
        );
        let e = from_toml(&text).unwrap_err();
        let ConfigError::Parse { key, .. } = &e else {
            panic!("{e}");
        };
        assert_eq!(key, "robot.coupled_pairs[1][1]", "{e}");
    }

    #[test]
    fn key_at_finds_table_and_key() {
        let text = "[robot]\nname = \"x\"\n\n[controller]\nk_p = [1, 2]\n";
        let pos = text.find("[1, 2]").unwrap();
        assert_eq!(key_at(text, pos).as_deref(), Some("controller.k_p"));
        assert_eq!(key_at(text, 1).as_deref(), Some("robot"));
    }

    #[test]
    fn joints_accept_a_scalar_or_seven_numbers() {
        #[derive(Deserialize)]
        struct T {
            a: Joints,
            b: Joints,
        }
        let t: T = toml::from_str("a = 2\nb = [1, 2, 3, 4, 5, 6, 7.5]").unwrap();
        assert_eq!(t.a, Joints::splat(2.0));
        assert_eq!(t.b.0[6], 7.5);
        let e = toml::from_str::<T>("a = 2\nb = [1, 2, 3, 4, 5, 6, 7, 8]")
            .err()
            .unwrap();
        assert!(e.message().contains("got 8"), "{e}");
    }
}
