//! Saved worlds: the master pack (`pack.json`), the consolidated specimen (`specimen.json`) and
//! run checkpoints (`checkpoint.json`). One JSON layout, versioned:
//!
//! ```text
//! { "format": "arcdem-pack" | "arcdem-specimen" | "arcdem-checkpoint", "version": 1,
//!   "mix": {classes: [{shape, number_ratio}], density}, "law": {kind, …},
//!   "info": {…what the file is: pack or specimen measures, or the checkpoint's stage…},
//!   "state": {params, time, step_index,
//!             particles: {shape, x, y, angle, vx, vy, omega, mass, inertia, external_fx, external_fy},
//!             walls: [...], pairs, pair_history, wall_history} }
//! ```
//!
//! SI units throughout; particle fields are plain arrays (`pandas.DataFrame(d["state"]["particles"])`).
//! Floats are written in the shortest form that reads back to the same bits, and read back with
//! exact round-tripping, so a loaded file continues the saved run bit for bit.

use crate::output::write_atomic;
use anyhow::{bail, Context, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::protocol::ParticleMix;
use arcdem_core::world::WorldState;
use arcdem_core::World;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The text of `path`, gunzipped when its name ends in `.gz`.
pub fn read_text(path: &Path) -> Result<String> {
    let ctx = || format!("reading {}", path.display());
    if path.extension().is_some_and(|e| e == "gz") {
        gunzip_text(std::fs::File::open(path).with_context(ctx)?).with_context(ctx)
    } else {
        std::fs::read_to_string(path).with_context(ctx)
    }
}

/// The UTF-8 text of a gzip stream.
pub fn gunzip_text(gz: impl std::io::Read) -> std::io::Result<String> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(gz), &mut text)?;
    Ok(text)
}

/// File format version.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedWorld<M> {
    pub format: String,
    pub version: u32,
    pub mix: ParticleMix,
    pub law: LawSpec,
    pub info: M,
    pub state: WorldState,
}

impl<M: Serialize + DeserializeOwned> SavedWorld<M> {
    pub fn capture(format: &str, world: &World, mix: &ParticleMix, law: &LawSpec, info: M) -> Self {
        SavedWorld {
            format: format.to_string(),
            version: FORMAT_VERSION,
            mix: mix.clone(),
            law: law.clone(),
            info,
            state: world.state(),
        }
    }

    /// Write atomically (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = serde_json::to_vec(self)?;
        write_atomic(path, &bytes)
    }

    /// Read and check the format name and version. A name ending in `.gz` is read through
    /// gzip (`gzip -k pack.json` makes a master pack small enough to share or keep in git).
    pub fn load(path: &Path, format: &str) -> Result<Self> {
        Self::parse(&read_text(path)?, &path.display().to_string(), format)
    }

    /// Parse the text of a saved world (`origin` names it in errors) and check its format
    /// name and version.
    pub fn parse(text: &str, origin: &str, format: &str) -> Result<Self> {
        Self::parse_checked(text, origin, Some(format))
    }

    /// [`SavedWorld::parse`] for a saved world of any format (a pack, a specimen, a
    /// checkpoint), its version still checked.
    pub fn parse_any(text: &str, origin: &str) -> Result<Self> {
        Self::parse_checked(text, origin, None)
    }

    fn parse_checked(text: &str, origin: &str, format: Option<&str>) -> Result<Self> {
        let (found, v) = sniff(text, origin)?;
        if let Some(format) = format.filter(|f| *f != found) {
            bail!(
                "{}: expected an {format} file, found format \"{found}\"",
                origin
            );
        }
        if v != FORMAT_VERSION as u64 {
            bail!(
                "{}: file version {v}, this arcdem reads version {FORMAT_VERSION}",
                origin
            );
        }
        serde_json::from_str(text).with_context(|| format!("{}: malformed {found}", origin))
    }

    /// Rebuild the world.
    pub fn world(&self) -> Result<World> {
        let shapes = self.mix.shapes().map_err(|e| anyhow::anyhow!("{e}"))?;
        let law = self.law.build().map_err(|e| anyhow::anyhow!("law: {e}"))?;
        World::from_state(shapes, law, &self.state).map_err(|e| anyhow::anyhow!("state: {e}"))
    }
}

/// The `format` name and `version` of a saved world's text ("" and 0 where absent), read
/// without building the document (a tree of a 10 000-particle file would take ~20 MB).
fn sniff(text: &str, origin: &str) -> Result<(String, u64)> {
    #[derive(serde::Deserialize)]
    struct Head {
        #[serde(default)]
        format: Option<serde_json::Value>,
        #[serde(default)]
        version: Option<serde_json::Value>,
    }
    let head: Head =
        serde_json::from_str(text).with_context(|| format!("{}: not a JSON file", origin))?;
    let format = head
        .format
        .as_ref()
        .and_then(|f| f.as_str())
        .unwrap_or("")
        .to_string();
    let version = head.version.as_ref().and_then(|v| v.as_u64()).unwrap_or(0);
    Ok((format, version))
}
