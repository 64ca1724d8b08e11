//! Checkpoint of the complete scene state (bincode 2, standard config), shear histories and broad-phase state
//! included, so that a resumed run is bit-identical to an uninterrupted one.

use serde::{Deserialize, Serialize};

use crate::error::{DemError, Result};
use crate::scene::Scene;

/// Format version of checkpoint blobs; bump on any change of `Scene`'s serialised layout.
pub const CHECKPOINT_VERSION: u32 = 6;

#[derive(Serialize, Deserialize)]
struct Blob<S> {
    magic: [u8; 4],
    version: u32,
    scene: S,
}

impl Scene {
    /// The complete state as bytes.
    pub fn save_state(&self) -> Vec<u8> {
        let blob = Blob {
            magic: *b"DEMC",
            version: CHECKPOINT_VERSION,
            scene: self,
        };
        // Encoding into a Vec cannot fail for these plain data types.
        bincode::serde::encode_to_vec(&blob, bincode::config::standard()).unwrap_or_default()
    }

    /// Replaces the state by a saved one.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<()> {
        let (blob, _): (Blob<Scene>, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| DemError::Checkpoint(format!("cannot decode: {e}")))?;
        if &blob.magic != b"DEMC" {
            return Err(DemError::Checkpoint("not a DEM checkpoint".into()));
        }
        if blob.version != CHECKPOINT_VERSION {
            return Err(DemError::Checkpoint(format!(
                "format version {} (this build reads {CHECKPOINT_VERSION})",
                blob.version
            )));
        }
        *self = blob.scene;
        Ok(())
    }
}
