//! Saved worlds: the master pack (`pack.json`), the consolidated specimen (`specimen.json`) and
//! run checkpoints (`checkpoint.json`). One JSON layout, versioned:
//!
//! ```text
//! { "format": "arcdem-pack" | "arcdem-specimen" | "arcdem-checkpoint"
//!             | "arcdem-bench-pack" (`arcdem bench --save`, read by `bench --from` only), "version": 1,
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

    /// Write atomically (a temporary file renamed into place), gzipped when the name ends in
    /// `.gz` (as [`SavedWorld::load`] reads it).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = serde_json::to_vec(self)?;
        if path.extension().is_some_and(|e| e == "gz") {
            use std::io::Write;
            let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
            enc.write_all(&bytes)?;
            write_atomic(path, &enc.finish()?)
        } else {
            write_atomic(path, &bytes)
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use arcdem_core::{Vec2, WorldParams};

    fn tiny() -> (World, ParticleMix, LawSpec) {
        let mix = ParticleMix::paper();
        let law = LawSpec::default();
        let mut w = World::new(
            mix.shapes().unwrap(),
            law.build().unwrap(),
            WorldParams::default(),
        );
        w.add_particle(0, Vec2::new(0.01, 0.02), 0.3, mix.density);
        w.add_particle(2, Vec2::new(0.03, 0.02), -0.1, mix.density);
        (w, mix, law)
    }

    fn refusal<T: std::fmt::Debug>(r: Result<T>) -> String {
        format!("{:#}", r.expect_err("must be refused"))
    }

    #[test]
    fn loaders_read_back_exactly_and_refuse_what_they_cannot_read() {
        let (w, mix, law) = tiny();
        let text = serde_json::to_string(&SavedWorld::capture("arcdem-pack", &w, &mix, &law, 7u32))
            .unwrap();
        let back = SavedWorld::<u32>::parse(&text, "f.json", "arcdem-pack").unwrap();
        assert_eq!(back.info, 7);
        assert_eq!(back.world().unwrap().state_hash(), w.state_hash());
        let cases = [
            ("{", "f.json: not a JSON file"),
            (
                &text.replace("\"version\":1", "\"version\":2"),
                "file version 2",
            ),
            (
                &text.replace("\"info\":7", "\"info\":\"x\""),
                "malformed arcdem-pack",
            ),
        ];
        for (bad, needle) in cases {
            let e = refusal(SavedWorld::<u32>::parse(bad, "f.json", "arcdem-pack"));
            assert!(e.contains(needle), "{needle}: {e}");
        }
        let e = refusal(SavedWorld::<u32>::parse(&text, "f.json", "arcdem-specimen"));
        assert!(
            e.contains("expected an arcdem-specimen file, found format \"arcdem-pack\""),
            "{e}"
        );
        // a consistent document whose state is not: one y too many
        let bad = text.replacen("\"y\":[", "\"y\":[1.0,", 1);
        let e = refusal(
            SavedWorld::<u32>::parse(&bad, "f.json", "arcdem-pack").and_then(|s| s.world()),
        );
        assert!(
            e.contains("state: particles.y has 3 entries, particles.x has 2"),
            "{e}"
        );
    }

    #[test]
    fn a_gzipped_file_loads_like_the_plain_one() {
        use std::io::Write;
        let (w, mix, law) = tiny();
        let dir = std::env::temp_dir().join(format!("arcdem-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let plain = dir.join("pack.json");
        SavedWorld::capture("arcdem-pack", &w, &mix, &law, 1u32)
            .save(&plain)
            .unwrap();
        let gz = dir.join("pack.json.gz");
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        enc.write_all(&std::fs::read(&plain).unwrap()).unwrap();
        std::fs::write(&gz, enc.finish().unwrap()).unwrap();
        let a = SavedWorld::<u32>::load(&plain, "arcdem-pack").unwrap();
        let b = SavedWorld::<u32>::load(&gz, "arcdem-pack").unwrap();
        assert_eq!(a.state, b.state);
        // `save` gzips a name ending in .gz itself
        let saved = dir.join("saved.json.gz");
        a.save(&saved).unwrap();
        let head = std::fs::read(&saved).unwrap();
        assert_eq!(&head[..2], &[0x1f, 0x8b], "a gzip stream");
        assert_eq!(
            SavedWorld::<u32>::load(&saved, "arcdem-pack")
                .unwrap()
                .state,
            a.state
        );
        let e = refusal(SavedWorld::<u32>::load(
            &dir.join("missing.json"),
            "arcdem-pack",
        ));
        assert!(e.contains("reading") && e.contains("missing.json"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
