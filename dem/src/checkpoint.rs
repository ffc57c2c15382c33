//! The checkpoint file: a fixed little-endian header, then the world's dynamic state in
//! MessagePack (rmp-serde).
//!
//! ```text
//! byte  0..8   magic  b"KROSSACP"
//!       8..12  format version (u32)            = CHECKPOINT_FORMAT_VERSION
//!      12..20  scenario hash (u64)             Scenario::content_hash, 0 without a scenario
//!      20..28  step (u64)                      steps taken
//!      28..36  simulated time (f64, s)
//!      36..44  payload length (u64)
//!      44..52  payload checksum (u64)          FNV-1a 64 of the payload bytes
//!      52..    payload                         MessagePack, exactly `payload length` bytes
//! ```
//!
//! The payload holds what the physics needs and nothing it derives: each distinct core
//! once (its body-frame vertices and the face loops it was built from, from which
//! [`ConvexShape::new`] rebuilds it bit for bit), each shape slot's index into that
//! table, and [`WorldState`] without the shapes and core radii. The narrow-phase pair
//! caches, posed cores, gather lists and scratch of the backend are not stored (they only
//! skip work). The candidate pair lists and their Verlet reference are stored: they set
//! when the next rebuild happens, and the continuation is bit-identical only if it
//! happens at the same step.
//!
//! **Invariant:** reading never panics: a short, corrupt or foreign file is a
//! [`DemError::CheckpointFormat`] naming the byte offset and what was expected there; a
//! newer format is [`DemError::CheckpointVersion`]; a checkpoint of another scenario is
//! [`DemError::CheckpointScenario`].

use std::collections::HashMap;

use glam::DVec3;
use krossa_contact::ConvexShape;
use serde::{Deserialize, Serialize};

use crate::{DemError, WorldState};

/// The magic bytes that open a checkpoint file.
pub const CHECKPOINT_MAGIC: [u8; 8] = *b"KROSSACP";
/// The checkpoint format this build writes and reads.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;
/// Length of the fixed header (bytes).
pub const CHECKPOINT_HEADER_LEN: usize = 52;

/// FNV-1a 64-bit hash (offset basis 0xcbf29ce484222325, prime 0x100000001b3): a simple,
/// fixed, well-defined hash for checksums and scenario identities (not cryptographic).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The fixed header of a checkpoint file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckpointHeader {
    /// Format version.
    pub version: u32,
    /// Hash of the scenario the run was built from ([`crate::Scenario::content_hash`]);
    /// 0 for a world built without a scenario.
    pub scenario_hash: u64,
    /// Steps taken.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// Payload length (bytes).
    pub payload_len: u64,
    /// FNV-1a 64 of the payload.
    pub payload_checksum: u64,
}

fn format_error(offset: usize, expected: impl Into<String>) -> DemError {
    DemError::CheckpointFormat {
        offset: offset as u64,
        expected: expected.into(),
    }
}

impl CheckpointHeader {
    /// Reads and checks the header of `bytes` (magic, version, that the payload is
    /// complete and its checksum matches); the payload is not decoded.
    ///
    /// # Errors
    /// [`DemError::CheckpointFormat`] for a short or foreign file, a truncated or
    /// corrupt payload, trailing bytes; [`DemError::CheckpointVersion`] for another
    /// format version.
    pub fn read(bytes: &[u8]) -> Result<Self, DemError> {
        if bytes.len() < CHECKPOINT_HEADER_LEN {
            let got = bytes.len();
            if bytes.starts_with(b"{") {
                return Err(format_error(
                    0,
                    "the magic bytes KROSSACP of a binary krossa checkpoint \
                     (this looks like a JSON checkpoint of an earlier krossa, which is not read)",
                ));
            }
            return Err(format_error(
                got,
                format!(
                    "a {CHECKPOINT_HEADER_LEN}-byte checkpoint header (the file has {got} bytes: truncated)"
                ),
            ));
        }
        if bytes[..8] != CHECKPOINT_MAGIC {
            let hint = if bytes.starts_with(b"{") {
                " (this looks like a JSON checkpoint of an earlier krossa, which is not read)"
            } else {
                " (not a krossa checkpoint)"
            };
            return Err(format_error(
                0,
                format!("the magic bytes KROSSACP of a krossa checkpoint{hint}"),
            ));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]));
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
        let version = u32_at(8);
        if version != CHECKPOINT_FORMAT_VERSION {
            return Err(DemError::CheckpointVersion {
                found: version,
                supported: CHECKPOINT_FORMAT_VERSION,
            });
        }
        let header = Self {
            version,
            scenario_hash: u64_at(12),
            step: u64_at(20),
            time_s: f64::from_bits(u64_at(28)),
            payload_len: u64_at(36),
            payload_checksum: u64_at(44),
        };
        let have = (bytes.len() - CHECKPOINT_HEADER_LEN) as u64;
        if have < header.payload_len {
            return Err(format_error(
                bytes.len(),
                format!(
                    "{} payload bytes as the header says (the file ends after {have}: truncated)",
                    header.payload_len
                ),
            ));
        }
        if have > header.payload_len {
            return Err(format_error(
                CHECKPOINT_HEADER_LEN + header.payload_len as usize,
                format!(
                    "the end of the file after {} payload bytes ({} bytes follow)",
                    header.payload_len,
                    have - header.payload_len
                ),
            ));
        }
        let sum = fnv1a64(&bytes[CHECKPOINT_HEADER_LEN..]);
        if sum != header.payload_checksum {
            return Err(format_error(
                44,
                format!(
                    "payload checksum {:016x} as stored (the payload hashes to {sum:016x}: the file is corrupt)",
                    header.payload_checksum
                ),
            ));
        }
        if !(header.time_s.is_finite() && header.time_s >= 0.0) {
            return Err(format_error(
                28,
                format!("a finite time ≥ 0 s, found {}", header.time_s),
            ));
        }
        Ok(header)
    }
}

/// One distinct core: body-frame vertices and the face loops it was built from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ShapeRecord {
    vertices: Vec<DVec3>,
    faces: Vec<Vec<u32>>,
}

/// The face loops of one core's input, vertex indices per face.
pub(crate) type FaceLoops = Vec<Vec<u32>>;

/// A core's identity for de-duplication: its vertices' bits and its face loops.
type ShapeKey<'a> = (Vec<[u64; 3]>, &'a [Vec<u32>]);

#[derive(Serialize)]
struct PayloadRef<'a> {
    shapes: Vec<ShapeRecord>,
    shape_slots: Vec<u32>,
    state: &'a WorldState,
}

#[derive(Deserialize)]
struct Payload {
    shapes: Vec<ShapeRecord>,
    shape_slots: Vec<u32>,
    state: WorldState,
}

/// Encodes a checkpoint: `state` (its shapes are written through the table),
/// `shape_faces` the input face loops of each shape slot.
pub(crate) fn encode(
    state: &WorldState,
    shape_faces: &[FaceLoops],
    scenario_hash: u64,
) -> Result<Vec<u8>, DemError> {
    let shapes = &state.bodies.shapes;
    if shape_faces.len() != shapes.len() {
        return Err(DemError::Checkpoint(format!(
            "{} shapes but {} face lists",
            shapes.len(),
            shape_faces.len()
        )));
    }
    let mut table: Vec<ShapeRecord> = Vec::new();
    let mut index: HashMap<ShapeKey<'_>, u32> = HashMap::new();
    let mut slots = Vec::with_capacity(shapes.len());
    for (shape, faces) in shapes.iter().zip(shape_faces) {
        let bits: Vec<[u64; 3]> = shape
            .vertices()
            .iter()
            .map(|v| v.to_array().map(f64::to_bits))
            .collect();
        let k = *index.entry((bits, faces.as_slice())).or_insert_with(|| {
            table.push(ShapeRecord {
                vertices: shape.vertices().to_vec(),
                faces: faces.clone(),
            });
            (table.len() - 1) as u32
        });
        slots.push(k);
    }
    let payload = rmp_serde::to_vec(&PayloadRef {
        shapes: table,
        shape_slots: slots,
        state,
    })
    .map_err(|e| DemError::Checkpoint(format!("cannot encode the state: {e}")))?;
    let mut out = Vec::with_capacity(CHECKPOINT_HEADER_LEN + payload.len());
    out.extend_from_slice(&CHECKPOINT_MAGIC);
    out.extend_from_slice(&CHECKPOINT_FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&scenario_hash.to_le_bytes());
    out.extend_from_slice(&state.step.to_le_bytes());
    out.extend_from_slice(&state.time_s.to_bits().to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Decodes a checkpoint written by [`encode`] for a world whose scenario hash is
/// `expected_hash`: the state with its shapes rebuilt (core radii not yet filled in),
/// and the face loops of each shape slot.
pub(crate) fn decode(
    bytes: &[u8],
    expected_hash: u64,
) -> Result<(WorldState, Vec<FaceLoops>), DemError> {
    let header = CheckpointHeader::read(bytes)?;
    if header.scenario_hash != expected_hash {
        return Err(DemError::CheckpointScenario {
            found: header.scenario_hash,
            expected: expected_hash,
        });
    }
    let payload = &bytes[CHECKPOINT_HEADER_LEN..];
    let mut rest: &[u8] = payload;
    let decoded: Result<Payload, _> = rmp_serde::from_read(&mut rest);
    let at = CHECKPOINT_HEADER_LEN + (payload.len() - rest.len());
    let p = decoded.map_err(|e| {
        format_error(
            at,
            format!("the MessagePack checkpoint state (decoding stopped: {e})"),
        )
    })?;
    if !rest.is_empty() {
        return Err(format_error(at, "the end of the payload"));
    }
    let mut state = p.state;
    if state.step != header.step || state.time_s.to_bits() != header.time_s.to_bits() {
        return Err(format_error(
            20,
            format!(
                "the step and time of the stored state (header: step {}, t = {} s; state: step {}, t = {} s)",
                header.step, header.time_s, state.step, state.time_s
            ),
        ));
    }
    let mut built = Vec::with_capacity(p.shapes.len());
    for (k, rec) in p.shapes.iter().enumerate() {
        let faces: Vec<Vec<usize>> = rec
            .faces
            .iter()
            .map(|f| f.iter().map(|&i| i as usize).collect())
            .collect();
        let shape = ConvexShape::new(rec.vertices.clone(), &faces).map_err(|e| {
            DemError::Checkpoint(format!("shape {k} of the shape table is invalid: {e}"))
        })?;
        built.push(shape);
    }
    let mut shapes = Vec::with_capacity(p.shape_slots.len());
    let mut faces = Vec::with_capacity(p.shape_slots.len());
    for (slot, &k) in p.shape_slots.iter().enumerate() {
        let (Some(shape), Some(rec)) = (built.get(k as usize), p.shapes.get(k as usize)) else {
            return Err(DemError::Checkpoint(format!(
                "shape slot {slot} refers to shape {k}; the table has {}",
                built.len()
            )));
        };
        shapes.push(shape.clone());
        faces.push(rec.faces.clone());
    }
    state.bodies.shapes = shapes;
    Ok((state, faces))
}
