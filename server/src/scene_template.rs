//! Claim bodies without parsing: a point's scene as JSON text cut where a job's `seed` and
//! `realization` go, cached per point, so a claim answers by pasting two numbers in.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Cached [`SceneTemplate`]s by point id. Points are written once, with their sweep, and never
/// changed or deleted, so an entry stays right; the map is emptied when it gets large.
#[derive(Debug, Default)]
pub struct SceneTemplates(Mutex<HashMap<i64, Arc<SceneTemplate>>>);

/// Points whose templates are kept (a few kB each).
const SCENE_TEMPLATES_KEPT: usize = 16_384;

impl SceneTemplates {
    /// The template of point `point`, whose stored scene is `stored` (built on first use).
    pub fn get(&self, point: i64, stored: &str) -> Result<Arc<SceneTemplate>, serde_json::Error> {
        if let Some(t) = self.0.lock().expect("scene templates lock").get(&point) {
            return Ok(t.clone());
        }
        let t = Arc::new(SceneTemplate::new(stored)?);
        let mut map = self.0.lock().expect("scene templates lock");
        if map.len() >= SCENE_TEMPLATES_KEPT {
            map.clear();
        }
        map.insert(point, t.clone());
        Ok(t)
    }
}

/// A point's scene as the JSON text [`crate::queue::Lease::scene`] serialises, cut at the two
/// places where the job's `seed` and `realization` go: built once per point by serialising the
/// scene with two sentinel numbers and splitting at them. When a sentinel is not found exactly
/// once (it occurs elsewhere in the scene), the template keeps the parsed scene and serialises
/// it per claim instead.
#[derive(Debug)]
pub enum SceneTemplate {
    /// Text before, between and after the two numbers; `seed_first` tells their order.
    Cut {
        /// The three pieces of text.
        parts: [String; 3],
        /// Whether the seed comes before the realization.
        seed_first: bool,
    },
    /// The stored scene, parsed.
    Parsed(serde_json::Value),
}

impl SceneTemplate {
    /// The sentinel of the seed (a number no scene is likely to hold).
    pub(crate) const SEED: u64 = 18_446_744_073_709_551_557;
    /// The sentinel of the realization.
    pub(crate) const REALIZATION: u64 = 18_446_744_073_709_551_533;

    /// The template of the stored scene text `stored`.
    pub fn new(stored: &str) -> Result<SceneTemplate, serde_json::Error> {
        let mut scene: serde_json::Value = serde_json::from_str(stored)?;
        if !scene.is_object() {
            return Ok(SceneTemplate::Parsed(scene));
        }
        let original = scene.clone();
        scene["seed"] = serde_json::Value::from(Self::SEED);
        scene["realization"] = serde_json::Value::from(Self::REALIZATION);
        let text = serde_json::to_string(&scene)?;
        let (seed, real) = (Self::SEED.to_string(), Self::REALIZATION.to_string());
        let once = |needle: &str| {
            let mut it = text.match_indices(needle);
            match (it.next(), it.next()) {
                (Some((i, _)), None) => Some(i),
                _ => None,
            }
        };
        let (Some(s), Some(r)) = (once(&seed), once(&real)) else {
            return Ok(SceneTemplate::Parsed(original));
        };
        let ((a, a_len), (b, b_len)) = if s < r {
            ((s, seed.len()), (r, real.len()))
        } else {
            ((r, real.len()), (s, seed.len()))
        };
        Ok(SceneTemplate::Cut {
            parts: [
                text[..a].to_string(),
                text[a + a_len..b].to_string(),
                text[b + b_len..].to_string(),
            ],
            seed_first: s < r,
        })
    }

    /// Append the scene of the job (`seed`, `realization`) to `out`.
    pub fn write(&self, out: &mut Vec<u8>, seed: u64, realization: u64) {
        match self {
            SceneTemplate::Cut { parts, seed_first } => {
                let (x, y) = if *seed_first {
                    (seed, realization)
                } else {
                    (realization, seed)
                };
                out.extend_from_slice(parts[0].as_bytes());
                out.extend_from_slice(x.to_string().as_bytes());
                out.extend_from_slice(parts[1].as_bytes());
                out.extend_from_slice(y.to_string().as_bytes());
                out.extend_from_slice(parts[2].as_bytes());
            }
            SceneTemplate::Parsed(scene) => {
                let mut scene = scene.clone();
                if scene.is_object() || scene.is_null() {
                    scene["seed"] = serde_json::Value::from(seed);
                    scene["realization"] = serde_json::Value::from(realization);
                }
                // Serialising a Value into a Vec cannot fail.
                let _ = serde_json::to_writer(out, &scene);
            }
        }
    }
}
