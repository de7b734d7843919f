//! A job's manifest entry: what it computed, the checksums of its files, how long it took.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::spec::{Job, Settings};

/// The SHA-256 of `bytes`, in lowercase hex.
pub fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// One output file of a job.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRecord {
    /// Its name in the job's folder.
    pub name: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its SHA-256, lowercase hex.
    pub sha256: String,
}

/// How a job ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    /// Its map was computed and written.
    Done,
    /// It has no map; `reason` says why (the same inputs fail the same way again).
    Failed,
}

/// Where and how long a job ran: the only part of an entry that differs between runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Wall time of the job, s.
    pub wall_s: f64,
    /// The machine's host name.
    pub host: String,
    /// The shard that ran it, `K/N`.
    pub shard: String,
    /// The regionmap version.
    pub version: String,
}

/// A job's manifest entry (`jobs/<id>/manifest.json`), written after all its files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The job and its arm.
    pub job: Job,
    /// The study's settings.
    pub settings: Settings,
    /// Done or failed.
    pub status: JobStatus,
    /// Why it failed.
    pub reason: Option<String>,
    /// Grid points by status name (`ok`, `no_solution`, …), in the order of
    /// [`crate::status::PointStatus::ALL`]; with `optimal`, also `certified` (points whose
    /// optimum passed the maximum principle).
    pub counts: Vec<(String, usize)>,
    /// The output files.
    pub files: Vec<FileRecord>,
    /// Where and how long it ran.
    pub run: RunInfo,
}

/// Why an entry does not vouch for a job's outputs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Stale {
    /// No entry, or one that cannot be read.
    Missing,
    /// The entry is of another job or other settings.
    Other,
    /// A file is missing or its checksum differs.
    File(String),
}

impl std::fmt::Display for Stale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stale::Missing => write!(f, "no manifest entry"),
            Stale::Other => write!(f, "its entry is of other parameters"),
            Stale::File(name) => write!(f, "{name} is missing or does not match its checksum"),
        }
    }
}

/// The entry of `job` in `dir` (the job's folder) if it vouches for its files: the same
/// job and settings, every file present with its size and checksum.
pub fn verified(dir: &Path, job: &Job, settings: &Settings) -> Result<Entry, Stale> {
    let text = std::fs::read(dir.join("manifest.json")).map_err(|_| Stale::Missing)?;
    let entry: Entry = serde_json::from_slice(&text).map_err(|_| Stale::Missing)?;
    if entry.job != *job || entry.settings != *settings {
        return Err(Stale::Other);
    }
    for f in &entry.files {
        let ok = std::fs::read(dir.join(&f.name))
            .is_ok_and(|b| b.len() as u64 == f.bytes && sha256(&b) == f.sha256);
        if !ok {
            return Err(Stale::File(f.name.clone()));
        }
    }
    Ok(entry)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_strings() {
        // FIPS 180-2, appendix B.1, and the empty message.
        assert_eq!(
            sha256(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }
}
