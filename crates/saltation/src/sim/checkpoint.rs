//! Checkpoints of a [`Simulation`]: all of its state, so that a run stopped
//! at a step continues from the file with the bits it would have had.
//!
//! What a checkpoint holds: the scene (as JSON, whose floats read back bit
//! for bit), the seed, the DEM engine (`saltation_dem`'s own checkpoint:
//! particles, pair list with contact and rolling histories, sleep counters,
//! clock), the wind profile with its window and logarithm cache, every
//! tracer with its random stream, the feeder with its stream and pending
//! mass, the incremental sets of the coupling (solid bins, tracer subset,
//! activity since the last window), the displacement sleeping rule's
//! per-grain state, the built-in observers with everything they
//! recorded (series, camera frames, hops, splash, profiles), and the
//! [`Simulation::run_notes`] (the run driver's legs). It does **not**
//! hold user forcings ([`Simulation::add_forcing`]) or user observers
//! ([`Simulation::add_observer`]): add them again after
//! [`Simulation::load_state`].
//!
//! Layout: the 8-byte magic `SALTSIM\0`, a little-endian `u32` format
//! version ([`STATE_VERSION`]), the state as `postcard` (serde) records
//! (f64s stored as their bits: the simulation, then the run notes), the
//! continuation probe (two little-endian `u64`s: a step
//! count, 0 for none, and a hash), and a trailer of the length of the record
//! and probe and their 64-bit FNV-1a hash (little-endian `u64`s): a file cut
//! short or changed on disk is an error, never a state with wrong indices in
//! it. Format 1 (no run notes, no probe) is still read.
//!
//! **The continuation probe.** A state continues bit for bit only with
//! arithmetic that is bit for bit the writer's: the same code, compiler and
//! target. Another build reads the same format and continues with its own
//! rounding: the same model, not the same bits. So the writer takes a copy
//! of the state a few steps further ([`Simulation::probe_steps`]: one sample
//! interval, wind window and tracer step at least) and stores the hash of
//! the copy's state there; [`Simulation::load_state_checked`] repeats the
//! steps on a copy of what it loaded and compares ([`Continuation`]). Equal
//! hashes show that the loading build steps this very state as the writer
//! did over those steps (code paths the state reaches later are not
//! probed); different ones show that it does not.

use std::borrow::Cow;
use std::io::{Read, Write};

use glam::DVec3;
use saltation_dem::{Gravity, Simulation as Dem};
use saltation_turbulence::TracerBatch;
use saltation_wind::SolidBins;
use serde::{Deserialize, Serialize};

use super::{Activity, Observers, SimError, Simulation, StillState};
use crate::forcing::{Feed, FluidForce, SceneForcing};
use crate::scene::SceneConfig;

const MAGIC: &[u8; 8] = b"SALTSIM\0";
/// Version of the simulation checkpoint format written by this build (2:
/// with the continuation probe). Format 1 is read too.
pub const STATE_VERSION: u32 = 2;

/// What a checkpoint's continuation probe says about the build that loads
/// it ([`Simulation::load_state_checked`]; see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Continuation {
    /// This build stepped a copy of the saved state `steps` steps further to
    /// the very bits the writing build reached: it continues the run as the
    /// writer would have.
    Same {
        /// Steps of the probe.
        steps: u64,
    },
    /// This build reached other bits over the probe's `steps` steps (or
    /// failed to step them): its arithmetic is not the writer's (another
    /// version, compiler, target or flags). The run continues with the same
    /// model, but not with the bits a straight run of the writing build has.
    Differs {
        /// Steps of the probe.
        steps: u64,
    },
    /// The checkpoint has no probe (format 1, or a state the writing build
    /// could not step further).
    Unknown,
}

impl Continuation {
    /// `Some(true)` for [`Continuation::Same`], `Some(false)` for
    /// [`Continuation::Differs`], `None` without a probe.
    ///
    /// ```
    /// use saltation::sim::Continuation;
    /// assert_eq!(Continuation::Differs { steps: 10 }.same_bits(), Some(false));
    /// assert_eq!(Continuation::Unknown.probe_steps(), None);
    /// ```
    pub fn same_bits(&self) -> Option<bool> {
        match self {
            Continuation::Same { .. } => Some(true),
            Continuation::Differs { .. } => Some(false),
            Continuation::Unknown => None,
        }
    }

    /// The probe's steps, `None` without a probe.
    pub fn probe_steps(&self) -> Option<u64> {
        match *self {
            Continuation::Same { steps } | Continuation::Differs { steps } => Some(steps),
            Continuation::Unknown => None,
        }
    }
}

/// Everything of a [`Simulation`] but the parts rebuilt from the scene
/// (gravity, the sampling clocks), derived (the tracer subset as indices)
/// or scratch (the window's solid bins), and the user's own forcings and
/// observers. Borrowed when
/// saved, owned when loaded.
#[derive(Serialize, Deserialize)]
struct Saved<'a> {
    scene_json: Cow<'a, str>,
    seed: u64,
    dem: Cow<'a, [u8]>,
    fluid: Cow<'a, FluidForce>,
    feed: Cow<'a, Feed>,
    tracers: Cow<'a, Option<TracerBatch>>,
    tracer_list: Cow<'a, [u32]>,
    subset_h0: Option<f64>,
    solid_static: Cow<'a, SolidBins>,
    static_y: Cow<'a, [f64]>,
    moved_fine: Cow<'a, Activity>,
    moved_window: Cow<'a, Activity>,
    awake_now: Cow<'a, [u32]>,
    observers: Cow<'a, Observers>,
    particle_steps: u64,
    shields_ratio: f64,
    feed_rate: f64,
    air_stress: Cow<'a, [f64]>,
    still: Cow<'a, Option<StillState>>,
}

fn bad(what: impl std::fmt::Display) -> SimError {
    SimError::Checkpoint(what.to_string())
}

impl Simulation {
    /// Writes the simulation's state to `w` (see the module docs for what
    /// it holds); [`Simulation::load_state`] continues from it bit for bit.
    /// Take it between steps, before [`Simulation::finish_observers`] (which
    /// closes the camera's last frame). It also steps a copy of the state
    /// [`Simulation::probe_steps`] steps further for the continuation probe
    /// (the module docs): the cost of those steps and of one load. A loop
    /// that saves far more often than it will ever resume can leave the
    /// probe out with [`Simulation::save_state_unprobed`].
    ///
    /// ```no_run
    /// use saltation::bed::settled_bed;
    /// use saltation::{SceneConfig, Simulation};
    ///
    /// let scene = SceneConfig::small(20.0, 6.0, 4.0);
    /// let (bed, _) = settled_bed(&scene, 1, &std::env::temp_dir().join("saltation-beds")).unwrap();
    /// let mut sim = Simulation::new(scene, &bed, 1).unwrap();
    /// for _ in 0..1000 {
    ///     sim.step().unwrap();
    /// }
    /// let mut saved = Vec::new();
    /// sim.save_state(&mut saved).unwrap();
    /// let mut resumed = Simulation::load_state(saved.as_slice()).unwrap();
    /// sim.step().unwrap();
    /// resumed.step().unwrap();
    /// assert_eq!(sim.flux().to_bits(), resumed.flux().to_bits());
    /// ```
    pub fn save_state(&self, w: impl Write) -> Result<(), SimError> {
        self.write_state(w, true)
    }

    /// [`Simulation::save_state`] without the continuation probe: the cost
    /// of serializing the state only; a load of it reports
    /// [`Continuation::Unknown`].
    ///
    /// ```no_run
    /// use saltation::sim::Continuation;
    /// use saltation::Simulation;
    /// let sim = Simulation::load_state_path(std::path::Path::new("run1/checkpoint.bin")).unwrap();
    /// let mut quick = Vec::new();
    /// sim.save_state_unprobed(&mut quick).unwrap();
    /// let (_, check) = Simulation::load_state_checked(quick.as_slice()).unwrap();
    /// assert_eq!(check, Continuation::Unknown);
    /// ```
    pub fn save_state_unprobed(&self, w: impl Write) -> Result<(), SimError> {
        self.write_state(w, false)
    }

    fn write_state(&self, mut w: impl Write, probed: bool) -> Result<(), SimError> {
        let body = self.state_record()?;
        let steps = self.probe_steps();
        let probe = probed
            .then(|| probe_hash(&body, steps))
            .flatten()
            .map_or([0, 0], |h| [steps, h]);
        w.write_all(MAGIC).map_err(bad)?;
        w.write_all(&STATE_VERSION.to_le_bytes()).map_err(bad)?;
        let mut hashed = Fnv1a::new(&mut w);
        hashed.write_all(&body).map_err(bad)?;
        for v in probe {
            hashed.write_all(&v.to_le_bytes()).map_err(bad)?;
        }
        let (len, hash) = (hashed.len, hashed.hash);
        w.write_all(&len.to_le_bytes()).map_err(bad)?;
        w.write_all(&hash.to_le_bytes()).map_err(bad)?;
        w.flush().map_err(bad)
    }

    /// Steps of the continuation probe of this simulation's checkpoints
    /// (module docs): the longest of its clocks (sample interval, tracer
    /// step, wind window, the displacement rule's check), so that the probe
    /// passes each of them at least once; 1 000 for the paper scene.
    pub fn probe_steps(&self) -> u64 {
        let still = self.still.as_ref().map_or(1, |s| s.rule.every);
        self.sample_every
            .max(self.fine_every)
            .max(self.window_steps)
            .max(still)
    }

    /// The postcard record of the state (the checkpoint without its head,
    /// probe and trailer).
    fn state_record(&self) -> Result<Vec<u8>, SimError> {
        let mut record = Vec::new();
        self.write_record(&mut record)?;
        Ok(record)
    }

    /// Writes [`Simulation::state_record`] to `w`: the [`Saved`] record,
    /// then (from format 2 on) the run notes as a second one.
    fn write_record(&self, mut w: impl Write) -> Result<(), SimError> {
        let scene_json = serde_json::to_string(&self.scene).map_err(bad)?;
        let mut dem = Vec::new();
        self.dem.save_checkpoint(&mut dem)?;
        let saved = Saved {
            scene_json: Cow::Owned(scene_json),
            seed: self.seed,
            dem: Cow::Owned(dem),
            fluid: Cow::Borrowed(&self.forcing.fluid),
            feed: Cow::Borrowed(&self.forcing.feed),
            tracers: Cow::Borrowed(&self.tracers),
            tracer_list: Cow::Borrowed(&self.tracer_list),
            subset_h0: self.subset_h0,
            solid_static: Cow::Borrowed(&self.solid_static),
            static_y: Cow::Borrowed(&self.static_y),
            moved_fine: Cow::Borrowed(&self.moved_fine),
            moved_window: Cow::Borrowed(&self.moved_window),
            awake_now: Cow::Borrowed(&self.awake_now),
            observers: Cow::Borrowed(&self.observers),
            particle_steps: self.particle_steps,
            shields_ratio: self.shields_ratio,
            feed_rate: self.feed_rate,
            air_stress: Cow::Borrowed(&self.air_stress),
            still: Cow::Borrowed(&self.still),
        };
        postcard::to_io(&saved, &mut w).map_err(bad)?;
        postcard::to_io(self.run_notes.as_str(), w)
            .map(drop)
            .map_err(bad)
    }

    /// A simulation continued from a state written by
    /// [`Simulation::save_state`], at the step it was saved; its scene and
    /// seed are the saved ones ([`Simulation::scene`], [`Simulation::seed`]).
    /// A file that is not such a state, is truncated, or does not fit
    /// itself (array lengths, grain count) is a [`SimError::Checkpoint`].
    pub fn load_state(r: impl Read) -> Result<Self, SimError> {
        let stored = read_state(r)?;
        Self::from_record(&stored.record, stored.version)
    }

    /// [`Simulation::load_state`], and what the checkpoint's continuation
    /// probe says about this build (module docs): a copy of the loaded
    /// state is stepped as far as the writer stepped its own, and the two
    /// hashes are compared. Costs those steps and one more load.
    ///
    /// ```no_run
    /// use saltation::sim::Continuation;
    /// use saltation::Simulation;
    ///
    /// let (sim, check) =
    ///     Simulation::load_state_path_checked(std::path::Path::new("run1/checkpoint.bin")).unwrap();
    /// if let Continuation::Differs { steps } = check {
    ///     eprintln!("not the writer's arithmetic over {steps} steps: the same model, other bits");
    /// }
    /// # drop(sim);
    /// ```
    pub fn load_state_checked(r: impl Read) -> Result<(Self, Continuation), SimError> {
        let stored = read_state(r)?;
        let sim = Self::from_record(&stored.record, stored.version)?;
        let check = match stored.probe {
            None => Continuation::Unknown,
            Some(Probe { steps, hash }) if probe_hash(&stored.record, steps) == Some(hash) => {
                Continuation::Same { steps }
            }
            Some(Probe { steps, .. }) => Continuation::Differs { steps },
        };
        Ok((sim, check))
    }

    /// The simulation of a state record of format `version` (1: without
    /// the run notes).
    fn from_record(body: &[u8], version: u32) -> Result<Self, SimError> {
        let corrupt = |e: postcard::Error| bad(format!("truncated or corrupt checkpoint ({e})"));
        let (saved, mut rest): (Saved<'_>, _) = postcard::take_from_bytes(body).map_err(corrupt)?;
        let mut notes = String::new();
        if version >= 2 {
            let (n, after): (&str, _) = postcard::take_from_bytes(rest).map_err(corrupt)?;
            (notes, rest) = (n.to_owned(), after);
        }
        if !rest.is_empty() {
            return Err(bad(format!(
                "{} bytes after the end of the checkpoint",
                rest.len()
            )));
        }
        let mut sim = Self::from_saved(saved)?;
        sim.run_notes = notes;
        Ok(sim)
    }
}

/// A checkpoint's continuation probe: the hash of the state `steps` steps
/// after the saved one.
#[derive(Clone, Copy)]
struct Probe {
    steps: u64,
    hash: u64,
}

/// What a checkpoint file holds between its head and its trailer.
struct Stored {
    /// The state record ([`Simulation::state_record`]).
    record: Vec<u8>,
    /// `None` in format 1 or where the writer had none.
    probe: Option<Probe>,
    version: u32,
}

/// The record of a checkpoint read from `r`, with its probe, checked
/// against the trailer.
fn read_state(mut r: impl Read) -> Result<Stored, SimError> {
    let mut head = [0u8; 12];
    r.read_exact(&mut head)
        .map_err(|_| bad("not a saltation simulation checkpoint (too short)"))?;
    if &head[..8] != MAGIC {
        return Err(bad("not a saltation simulation checkpoint (bad magic)"));
    }
    let version = u32::from_le_bytes([head[8], head[9], head[10], head[11]]);
    if !(1..=STATE_VERSION).contains(&version) {
        return Err(bad(format!(
            "unsupported checkpoint version {version} (this build reads 1 to {STATE_VERSION})"
        )));
    }
    let mut body = Vec::new();
    r.read_to_end(&mut body).map_err(bad)?;
    let Some([len, hash]) = pop_words(&mut body) else {
        return Err(bad("truncated checkpoint (no trailer)"));
    };
    if len != body.len() as u64 {
        return Err(bad(format!(
            "truncated or extended checkpoint ({} bytes of state, the trailer says {len})",
            body.len()
        )));
    }
    let mut check = Fnv1a::new(std::io::sink());
    check.write_all(&body).map_err(bad)?;
    if check.hash != hash {
        return Err(bad(
            "corrupt checkpoint (its hash does not match its bytes)",
        ));
    }
    let probe = match version {
        1 => None,
        _ => match pop_words(&mut body) {
            Some([0, _]) => None,
            Some([steps, hash]) => Some(Probe { steps, hash }),
            None => return Err(bad("truncated checkpoint (no probe)")),
        },
    };
    Ok(Stored {
        record: body,
        probe,
        version,
    })
}

/// The last 16 bytes of `bytes` as two little-endian `u64`s, taken off it;
/// `None` if it is shorter.
fn pop_words(bytes: &mut Vec<u8>) -> Option<[u64; 2]> {
    let at = bytes.len().checked_sub(16)?;
    let word = |k: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[at + 8 * k..at + 8 * k + 8]);
        u64::from_le_bytes(b)
    };
    let words = [word(0), word(1)];
    bytes.truncate(at);
    Some(words)
}

/// The FNV-1a hash of the state record of a copy of `body` stepped `steps`
/// steps further, the continuation probe; `None` where the copy does not
/// load or step.
fn probe_hash(body: &[u8], steps: u64) -> Option<u64> {
    let mut copy = Simulation::from_record(body, STATE_VERSION).ok()?;
    for _ in 0..steps {
        copy.step().ok()?;
    }
    // Streamed into the hash: no second record in memory.
    let mut hashed = Fnv1a::new(std::io::sink());
    copy.write_record(&mut hashed).ok()?;
    Some(hashed.hash)
}

impl Simulation {
    /// The simulation of a parsed state record.
    fn from_saved(saved: Saved<'_>) -> Result<Self, SimError> {
        let scene = SceneConfig::from_json(&saved.scene_json)
            .map_err(|e| bad(format!("the saved scene does not read back: {e}")))?;
        if serde_json::to_string(&scene).map_err(bad)? != saved.scene_json {
            return Err(bad("the saved scene does not read back bit for bit"));
        }
        scene.validate()?;
        let dem = Dem::load_checkpoint(&saved.dem[..], scene.contact_law()?)?;
        let n = dem.particles().len();
        let fluid = saved.fluid.into_owned();
        let tracers = saved.tracers.into_owned();
        let still = saved.still.into_owned();
        let (moved_fine, moved_window) = (
            saved.moved_fine.into_owned(),
            saved.moved_window.into_owned(),
        );
        let cells = fluid.wind.grid().cells();
        let fits = fluid.tracer_velocity.len() == n
            && fluid.tracer_acceleration.len() == n
            && fluid.per_grain_len() == n
            && saved.static_y.len() == n
            && moved_fine.mark.len() == n
            && moved_window.mark.len() == n
            && tracers.as_ref().is_none_or(|t| t.len() == n)
            && still
                .as_ref()
                .is_none_or(|s| [s.anchor.len(), s.since.len(), s.seen.len()] == [n; 3])
            && saved.air_stress.len() == cells + 1
            && [&saved.tracer_list[..], &saved.awake_now[..]]
                .iter()
                .all(|l| l.iter().all(|&i| (i as usize) < n));
        if !fits {
            return Err(bad(format!(
                "its parts do not fit a bed of {n} grains and {cells} wind cells"
            )));
        }
        let gravity = Gravity::new(DVec3::new(0.0, -scene.gravity, 0.0));
        let fluid_solid = fluid.wind.new_solid_bins();
        let mut sim = Simulation {
            sample_every: scene.steps_in(scene.sample_interval),
            fine_every: scene.tracer_every,
            window_steps: scene.wind_window_steps,
            visits_split_windows: Self::visits_split_windows(&scene),
            scene,
            seed: saved.seed,
            dem,
            forcing: SceneForcing::new(gravity, fluid, saved.feed.into_owned()),
            tracers,
            // The same list as indices (derived, not saved).
            tracer_subset: saved.tracer_list.iter().map(|&i| i as usize).collect(),
            tracer_list: saved.tracer_list.into_owned(),
            subset_h0: saved.subset_h0,
            // Refilled from the static bins and the awake grains at each
            // window end before it is read.
            solid: fluid_solid,
            solid_static: saved.solid_static.into_owned(),
            static_y: saved.static_y.into_owned(),
            moved_fine,
            moved_window,
            awake_now: saved.awake_now.into_owned(),
            scratch: Vec::new(),
            observers: saved.observers.into_owned(),
            extra: Vec::new(),
            particle_steps: saved.particle_steps,
            shields_ratio: saved.shields_ratio,
            feed_rate: saved.feed_rate,
            air_stress: saved.air_stress.into_owned(),
            still,
            run_notes: String::new(),
        };
        // The engine's run settings that its checkpoint does not hold.
        sim.place_deep_sleep()?;
        Ok(sim)
    }

    /// Writes [`Simulation::save_state`] to `path` through a temporary file
    /// beside it, renamed over `path` once complete: a run killed while
    /// writing leaves the previous checkpoint whole.
    pub fn save_state_path(&self, path: &std::path::Path) -> Result<(), SimError> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        let io = |e: std::io::Error| bad(format!("{}: {e}", path.display()));
        {
            let file = std::fs::File::create(&tmp).map_err(io)?;
            let mut w = std::io::BufWriter::new(file);
            self.save_state(&mut w)?;
            w.into_inner()
                .map_err(|e| io(e.into_error()))?
                .sync_all()
                .map_err(io)?;
        }
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// [`Simulation::load_state`] from a file.
    pub fn load_state_path(path: &std::path::Path) -> Result<Self, SimError> {
        Self::load_state(open(path)?)
    }

    /// [`Simulation::load_state_checked`] from a file.
    pub fn load_state_path_checked(
        path: &std::path::Path,
    ) -> Result<(Self, Continuation), SimError> {
        Self::load_state_checked(open(path)?)
    }
}

fn open(path: &std::path::Path) -> Result<std::io::BufReader<std::fs::File>, SimError> {
    let file = std::fs::File::open(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    Ok(std::io::BufReader::new(file))
}

/// A writer that passes bytes on and keeps their count and 64-bit FNV-1a
/// hash (the checkpoint's trailer).
struct Fnv1a<W: Write> {
    inner: W,
    len: u64,
    hash: u64,
}

impl<W: Write> Fnv1a<W> {
    fn new(inner: W) -> Self {
        Fnv1a {
            inner,
            len: 0,
            hash: 0xcbf2_9ce4_8422_2325,
        }
    }
}

impl<W: Write> Write for Fnv1a<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        for &b in &buf[..n] {
            self.hash = (self.hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        self.len += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}
