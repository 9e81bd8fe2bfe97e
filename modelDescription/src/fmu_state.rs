//! FMU state: the in-memory snapshot behind an `fmi2FMUstate` (a deep copy of the model plus
//! the layer's bookkeeping) and its serialised form.
//!
//! Byte layout (all little-endian):
//! `magic "NPFMUST\0"` (8) | `format version` u32 | `guid` (u64 length + UTF-8) |
//! `total byte length` u64 | `SHA-256 of the payload` (32) | payload.
//! Payload: layer state (time, machine state, interface, start/stop time, next event time,
//! last successful time) then the model's own bytes (u64 length + bytes). A buffer with a
//! wrong magic, version, guid, length or checksum, or a truncated payload, is refused with the
//! reason; nothing is applied unless everything parsed.

use sha2::{Digest, Sha256};

use crate::machine::MachineState;
use crate::model::{FmuKind, Model};
use crate::state_io::{StateReader, StateWriter};

/// First bytes of every serialised FMU state.
pub const MAGIC: &[u8; 8] = b"NPFMUST\0";
/// Version of the byte layout.
pub const FORMAT_VERSION: u32 = 1;
/// Marks a live snapshot object (guards against foreign or freed pointers).
pub const SNAPSHOT_MAGIC: u64 = 0x4e50_534e_4150_5348;

/// The layer's own per-instance state, saved with the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerState {
    /// Current time, s.
    pub time: f64,
    /// Call-sequence state.
    pub state: MachineState,
    /// Interface instantiated.
    pub kind: FmuKind,
    /// Start time from fmi2SetupExperiment, s.
    pub start_time: f64,
    /// Stop time if defined, s.
    pub stop_time: Option<f64>,
    /// Next time event announced by the model (model exchange), s.
    pub next_event_time: Option<f64>,
    /// Time up to which the last step succeeded, s.
    pub last_successful_time: f64,
}

impl LayerState {
    /// The state right after instantiation or reset: time 0, Instantiated.
    pub fn fresh(kind: FmuKind) -> Self {
        LayerState {
            time: 0.0,
            state: MachineState::Instantiated,
            kind,
            start_time: 0.0,
            stop_time: None,
            next_event_time: None,
            last_successful_time: 0.0,
        }
    }
}

/// The object an `fmi2FMUstate` points to.
#[repr(C)]
pub struct Snapshot<M> {
    /// [`SNAPSHOT_MAGIC`] while alive.
    pub magic: u64,
    /// Tag of the description's guid (refuses a snapshot of another FMU).
    pub guid_tag: u64,
    /// Layer state.
    pub layer: LayerState,
    /// Deep copy of the model.
    pub model: M,
}

/// A 64-bit tag of a guid string (FNV-1a).
pub fn guid_tag(guid: &str) -> u64 {
    guid.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn opt(w: &mut StateWriter, x: Option<f64>) {
    w.bool(x.is_some());
    w.f64(x.unwrap_or(0.0));
}

/// Serialises a snapshot for the FMU whose guid is `guid`.
pub fn serialize<M: Model>(layer: &LayerState, model: &M, guid: &str) -> Vec<u8> {
    let mut p = StateWriter::new();
    p.f64(layer.time);
    p.u32(u32::from(layer.state.to_u16()));
    p.u32(match layer.kind {
        FmuKind::ModelExchange => 0,
        FmuKind::CoSimulation => 1,
    });
    p.f64(layer.start_time);
    opt(&mut p, layer.stop_time);
    opt(&mut p, layer.next_event_time);
    p.f64(layer.last_successful_time);
    let mut m = StateWriter::new();
    model.write_state(&mut m);
    p.bytes(&m.into_bytes());
    let payload = p.into_bytes();

    let mut h = StateWriter::new();
    h.raw(MAGIC);
    h.u32(FORMAT_VERSION);
    h.str(guid);
    let total = h.len() + 8 + 32 + payload.len();
    h.u64(total as u64);
    h.raw(&Sha256::digest(&payload));
    h.raw(&payload);
    h.into_bytes()
}

/// Parses serialised bytes; `template` (a clone of the live model) receives the model state.
pub fn deserialize<M: Model>(
    bytes: &[u8],
    guid: &str,
    mut template: M,
) -> Result<(LayerState, M), String> {
    let mut r = StateReader::new(bytes);
    let e = |x: crate::state_io::StateError| x.to_string();
    let magic = r.raw(8, "magic").map_err(e)?;
    if magic != MAGIC {
        return Err("not a NetPocket FMU state (wrong magic bytes)".into());
    }
    let version = r.u32("format version").map_err(e)?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "FMU state format version {version}, this binary reads {FORMAT_VERSION}"
        ));
    }
    let g = r.bytes("guid").map_err(e)?;
    if g != guid.as_bytes() {
        return Err(format!(
            "FMU state belongs to guid {}, this FMU is {guid}",
            String::from_utf8_lossy(g)
        ));
    }
    let total = r.u64("byte length").map_err(e)?;
    if total != bytes.len() as u64 {
        return Err(format!(
            "FMU state says {total} bytes, buffer has {}",
            bytes.len()
        ));
    }
    let sum = r.raw(32, "checksum").map_err(e)?;
    let payload = r.raw(r.remaining(), "payload").map_err(e)?;
    if Sha256::digest(payload).as_slice() != sum {
        return Err("FMU state checksum mismatch (corrupted bytes)".into());
    }
    let mut p = StateReader::new(payload);
    let time = p.f64("time").map_err(e)?;
    let st = p.u32("machine state").map_err(e)?;
    let state = u16::try_from(st)
        .ok()
        .and_then(MachineState::from_u16)
        .ok_or_else(|| format!("FMU state: machine state code {st} is unknown"))?;
    let kind = match p.u32("interface").map_err(e)? {
        0 => FmuKind::ModelExchange,
        1 => FmuKind::CoSimulation,
        k => return Err(format!("FMU state: interface code {k} is unknown")),
    };
    let start_time = p.f64("start time").map_err(e)?;
    let mut read_opt = |what: &str| -> Result<Option<f64>, String> {
        let some = p.bool(what).map_err(e)?;
        let x = p.f64(what).map_err(e)?;
        Ok(some.then_some(x))
    };
    let stop_time = read_opt("stop time")?;
    let next_event_time = read_opt("next event time")?;
    let last_successful_time = p.f64("last successful time").map_err(e)?;
    let model_bytes = p.bytes("model state").map_err(e)?;
    p.finish().map_err(e)?;
    let mut mr = StateReader::new(model_bytes);
    template
        .read_state(&mut mr)
        .map_err(|x| format!("model state: {x}"))?;
    mr.finish().map_err(|x| format!("model state: {x}"))?;
    Ok((
        LayerState {
            time,
            state,
            kind,
            start_time,
            stop_time,
            next_event_time,
            last_successful_time,
        },
        template,
    ))
}
