//! Checkpoints: the complete engine state in a small self-describing binary format.
//!
//! Layout (little endian): the 8-byte magic `SALTDEM\0`, a `u32` format version,
//! then named sections, each a 4-byte tag followed by its payload; `f64`s are
//! stored as their bit patterns, so a restarted run continues bit-identically.

use std::io::{Read, Write};

use glam::DVec3;

use crate::broad_phase::BroadPhaseKind;
use crate::contact::ContactLaw;
use crate::rolling::RollingResistance;
use crate::simulation::{SimConfig, SleepConfig};
use crate::{DemError, Particles, SimBox, Simulation, Status};

const MAGIC: &[u8; 8] = b"SALTDEM\0";
/// Version of the checkpoint format written by this crate.
pub const CHECKPOINT_VERSION: u32 = 2;

struct W<'a, T: Write>(&'a mut T);
impl<T: Write> W<'_, T> {
    fn tag(&mut self, t: &[u8; 4]) -> std::io::Result<()> {
        self.0.write_all(t)
    }
    fn u8(&mut self, v: u8) -> std::io::Result<()> {
        self.0.write_all(&[v])
    }
    fn u32(&mut self, v: u32) -> std::io::Result<()> {
        self.0.write_all(&v.to_le_bytes())
    }
    fn u64(&mut self, v: u64) -> std::io::Result<()> {
        self.0.write_all(&v.to_le_bytes())
    }
    fn f64(&mut self, v: f64) -> std::io::Result<()> {
        self.u64(v.to_bits())
    }
    fn vecs(&mut self, v: &[DVec3]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        for x in v {
            self.f64(x.x)?;
            self.f64(x.y)?;
            self.f64(x.z)?;
        }
        Ok(())
    }
    fn f64s(&mut self, v: &[f64]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        v.iter().try_for_each(|x| self.f64(*x))
    }
}

struct R<'a, T: Read>(&'a mut T);
fn bad(what: &str) -> DemError {
    DemError::BadFormat(format!("checkpoint: {what}"))
}
impl<T: Read> R<'_, T> {
    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], DemError> {
        let mut b = [0u8; N];
        self.0
            .read_exact(&mut b)
            .map_err(|_| bad("truncated file"))?;
        Ok(b)
    }
    fn tag(&mut self, t: &[u8; 4]) -> Result<(), DemError> {
        let got = self.bytes::<4>()?;
        if &got != t {
            return Err(bad(&format!(
                "expected section `{}`, found `{}`",
                String::from_utf8_lossy(t),
                String::from_utf8_lossy(&got)
            )));
        }
        Ok(())
    }
    fn u8(&mut self) -> Result<u8, DemError> {
        Ok(self.bytes::<1>()?[0])
    }
    fn u32(&mut self) -> Result<u32, DemError> {
        Ok(u32::from_le_bytes(self.bytes()?))
    }
    fn u64(&mut self) -> Result<u64, DemError> {
        Ok(u64::from_le_bytes(self.bytes()?))
    }
    fn f64(&mut self) -> Result<f64, DemError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self, expect: Option<usize>) -> Result<usize, DemError> {
        let n = self.u64()?;
        if n > (1 << 34) {
            return Err(bad("implausible array length"));
        }
        let n = n as usize;
        if let Some(e) = expect
            && e != n
        {
            return Err(bad(&format!("array of length {n}, expected {e}")));
        }
        Ok(n)
    }
    fn vecs(&mut self, expect: Option<usize>) -> Result<Vec<DVec3>, DemError> {
        let n = self.len(expect)?;
        (0..n)
            .map(|_| Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?)))
            .collect()
    }
    fn f64s(&mut self, expect: Option<usize>) -> Result<Vec<f64>, DemError> {
        let n = self.len(expect)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

impl<L: ContactLaw> Simulation<L> {
    /// Writes the complete state (particles, pair list with contact histories,
    /// wall histories, sleeping counters, rolling resistance with its springs,
    /// clock) to `w`.
    pub fn save_checkpoint(&self, mut w: impl Write) -> Result<(), DemError> {
        let mut w = W(&mut w);
        w.0.write_all(MAGIC)?;
        w.u32(CHECKPOINT_VERSION)?;
        w.tag(b"CLCK")?;
        w.f64(self.time)?;
        w.u64(self.step)?;
        w.f64(self.dt)?;
        w.f64(self.skin)?;
        w.tag(b"BOX ")?;
        w.f64(self.sim_box.lx())?;
        w.f64(self.sim_box.ly())?;
        w.f64(self.sim_box.lz())?;
        w.u8(u8::from(self.sim_box.top_wall()))?;
        w.tag(b"SLEP")?;
        match &self.sleep {
            None => w.u8(0)?,
            Some(s) => {
                // 1: the thresholds; 2: the same with `free_spin` (so files
                // without it keep the bytes of before).
                w.u8(if s.free_spin.is_some() { 2 } else { 1 })?;
                w.f64(s.speed)?;
                w.f64(s.acceleration)?;
                w.u32(s.steps)?;
                w.f64(s.wake_speed)?;
                w.f64(s.wake_acceleration)?;
                if let Some(t) = s.free_spin {
                    w.f64(t)?;
                }
            }
        }
        w.u8(match self.broad_kind {
            BroadPhaseKind::CellList => 0,
            BroadPhaseKind::ParryBvh => 1,
        })?;
        let p = &self.particles;
        w.tag(b"PART")?;
        w.vecs(&p.position)?;
        w.vecs(&p.velocity)?;
        w.vecs(&p.angular_velocity)?;
        w.f64s(&p.radius)?;
        w.f64s(&p.mass)?;
        w.f64s(&p.inertia)?;
        w.vecs(&p.force)?;
        w.vecs(&p.torque)?;
        w.u64(p.status.len() as u64)?;
        for s in &p.status {
            w.u8(*s as u8)?;
        }
        w.tag(b"PAIR")?;
        w.u64(self.pairs.len() as u64)?;
        for [i, j] in &self.pairs {
            w.u32(*i)?;
            w.u32(*j)?;
        }
        w.vecs(&self.history)?;
        w.tag(b"WALL")?;
        w.u64(self.wall_history.len() as u64)?;
        for [a, b] in &self.wall_history {
            w.vecs(&[*a, *b])?;
        }
        w.tag(b"VERL")?;
        w.vecs(&self.x_ref)?;
        w.f64(self.max_disp2)?;
        w.u8(u8::from(self.need_rebuild))?;
        w.u8(u8::from(self.primed))?;
        w.u64(self.rebuilds)?;
        w.u64(self.sleep_count.len() as u64)?;
        for c in &self.sleep_count {
            w.u32(*c)?;
        }
        // Version 2: rolling resistance and its springs.
        w.tag(b"ROLL")?;
        match &self.rolling {
            None => w.u8(0)?,
            Some(rr) => {
                w.u8(1)?;
                w.f64(rr.stiffness())?;
                w.f64(rr.friction())?;
                w.f64(rr.damping_ratio())?;
                w.vecs(&self.roll_history)?;
                w.u64(self.wall_roll_history.len() as u64)?;
                for [a, b] in &self.wall_roll_history {
                    w.vecs(&[*a, *b])?;
                }
            }
        }
        w.tag(b"END ")?;
        Ok(())
    }

    /// Writes a checkpoint file.
    pub fn save_checkpoint_path(&self, path: impl AsRef<std::path::Path>) -> Result<(), DemError> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        self.save_checkpoint(&mut f)?;
        f.flush()?;
        Ok(())
    }

    /// Restores a simulation from a checkpoint. The contact law is not stored
    /// and must be the one of the saved run for a bit-identical continuation.
    pub fn load_checkpoint(r: impl Read, law: L) -> Result<Self, DemError> {
        Self::read_checkpoint(r, law, None)
    }

    /// Starts a new run from a checkpoint's state, as [`restart`](Self::restart)
    /// does for an engine in memory, with the run's contact law, box and
    /// settings: the time step is checked against the run's law (not the
    /// saved one), the clock starts at zero, and everything else the checkpoint
    /// holds (positions, velocities, spins, statuses, forces, sleep counters,
    /// every contact history) is kept. The forces are the saved ones until the
    /// first step, as in a continuation.
    ///
    /// ```
    /// use glam::DVec3;
    /// use saltation_dem::{LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation};
    /// let mut p = Particles::new();
    /// p.push(DVec3::new(5e-4, 1e-4, 5e-4), 1e-4, 2650.0)?;
    /// let soft = LinearSpringDashpot::new(500.0, 0.5, 0.5)?;
    /// let config = SimConfig { dt: Some(1e-6), ..SimConfig::default() };
    /// let mut sim = Simulation::new(p, SimBox::new(1e-3, 1e-3, 1e-3)?, soft, config)?;
    /// sim.step(&mut []);
    /// let mut saved = Vec::new();
    /// sim.save_checkpoint(&mut saved)?;
    /// // Four times stiffer needs half the step: the saved 1 µs would be refused.
    /// let stiff = LinearSpringDashpot::new(2000.0, 0.5, 0.5)?;
    /// let run = SimConfig { dt: Some(5e-7), ..SimConfig::default() };
    /// let b = SimBox::new(1e-3, 1e-2, 1e-3)?;
    /// let sim = Simulation::restart_from_checkpoint(saved.as_slice(), stiff, b, run)?;
    /// assert_eq!((sim.time(), sim.dt()), (0.0, 5e-7));
    /// # Ok::<(), saltation_dem::DemError>(())
    /// ```
    pub fn restart_from_checkpoint(
        r: impl Read,
        law: L,
        sim_box: SimBox,
        config: SimConfig,
    ) -> Result<Self, DemError> {
        let mut sim = Self::read_checkpoint(r, law, Some(&config))?;
        sim.restart(sim_box, config)?;
        Ok(sim)
    }

    /// Reads a checkpoint; for a restart, the run's time step (`restart.dt`,
    /// or the law's default) replaces the saved one, so that the time-step
    /// check of another contact law sees the step the run will take.
    fn read_checkpoint(
        mut r: impl Read,
        law: L,
        restart: Option<&SimConfig>,
    ) -> Result<Self, DemError> {
        let mut r = R(&mut r);
        if &r.bytes::<8>()? != MAGIC {
            return Err(bad("not a saltation-dem checkpoint (bad magic)"));
        }
        let version = r.u32()?;
        // Version 1 (no rolling resistance) is still read.
        if version != CHECKPOINT_VERSION && version != 1 {
            return Err(bad(&format!(
                "unsupported version {version} (this build reads {CHECKPOINT_VERSION})"
            )));
        }
        r.tag(b"CLCK")?;
        let (time, step, dt, skin) = (r.f64()?, r.u64()?, r.f64()?, r.f64()?);
        r.tag(b"BOX ")?;
        let sim_box = SimBox::new(r.f64()?, r.f64()?, r.f64()?)?.with_top_wall(r.u8()? != 0);
        r.tag(b"SLEP")?;
        let sleep = match r.u8()? {
            0 => None,
            flag @ (1 | 2) => Some(SleepConfig {
                speed: r.f64()?,
                acceleration: r.f64()?,
                steps: r.u32()?,
                wake_speed: r.f64()?,
                wake_acceleration: r.f64()?,
                free_spin: if flag == 2 { Some(r.f64()?) } else { None },
            }),
            _ => return Err(bad("bad sleep flag")),
        };
        let broad_phase = match r.u8()? {
            0 => BroadPhaseKind::CellList,
            1 => BroadPhaseKind::ParryBvh,
            _ => return Err(bad("bad broad-phase kind")),
        };
        r.tag(b"PART")?;
        let position = r.vecs(None)?;
        let n = position.len();
        let mut p = Particles {
            position,
            velocity: r.vecs(Some(n))?,
            angular_velocity: r.vecs(Some(n))?,
            radius: r.f64s(Some(n))?,
            mass: r.f64s(Some(n))?,
            inertia: r.f64s(Some(n))?,
            force: r.vecs(Some(n))?,
            torque: r.vecs(Some(n))?,
            status: Vec::new(),
        };
        r.len(Some(n))?;
        for _ in 0..n {
            p.status
                .push(Status::from_u8(r.u8()?).ok_or_else(|| bad("bad status"))?);
        }
        r.tag(b"PAIR")?;
        let np = r.len(None)?;
        let mut pairs = Vec::with_capacity(np);
        for _ in 0..np {
            let (i, j) = (r.u32()?, r.u32()?);
            if i >= j || j as usize >= n {
                return Err(bad("bad pair"));
            }
            pairs.push([i, j]);
        }
        if pairs.windows(2).any(|w| w[0] >= w[1]) {
            return Err(bad("pair list not sorted"));
        }
        let history = r.vecs(Some(np))?;
        r.tag(b"WALL")?;
        r.len(Some(n))?;
        let mut wall_history = Vec::with_capacity(n);
        for _ in 0..n {
            let v = r.vecs(Some(2))?;
            wall_history.push([v[0], v[1]]);
        }
        r.tag(b"VERL")?;
        let x_ref = r.vecs(Some(n))?;
        let max_disp2 = r.f64()?;
        let need_rebuild = r.u8()? != 0;
        let primed = r.u8()? != 0;
        let rebuilds = r.u64()?;
        r.len(Some(n))?;
        let sleep_count = (0..n).map(|_| r.u32()).collect::<Result<Vec<_>, _>>()?;
        let mut rolling = None;
        if version >= 2 {
            r.tag(b"ROLL")?;
            match r.u8()? {
                0 => {}
                1 => {
                    let rr = RollingResistance::new(r.f64()?, r.f64()?, r.f64()?)?;
                    let rh = r.vecs(Some(np))?;
                    r.len(Some(n))?;
                    let mut wrh = Vec::with_capacity(n);
                    for _ in 0..n {
                        let v = r.vecs(Some(2))?;
                        wrh.push([v[0], v[1]]);
                    }
                    rolling = Some((rr, rh, wrh));
                }
                _ => return Err(bad("bad rolling-resistance flag")),
            }
        }
        r.tag(b"END ")?;
        let config = SimConfig {
            dt: restart.map_or(Some(dt), |c| c.dt),
            skin: Some(skin),
            broad_phase,
            sleep,
        };
        let mut sim = Simulation::new(p, sim_box, law, config)?;
        sim.time = time;
        sim.step = step;
        sim.pairs = pairs;
        sim.history = history;
        sim.wall_history = wall_history;
        sim.x_ref = x_ref;
        sim.max_disp2 = max_disp2;
        sim.need_rebuild = need_rebuild;
        sim.primed = primed;
        sim.rebuilds = rebuilds;
        sim.sleep_count = sleep_count;
        if let Some((rr, rh, wrh)) = rolling {
            sim.rolling = Some(rr);
            sim.roll_history = rh;
            sim.wall_roll_history = wrh;
        }
        sim.derive_pair_data();
        sim.mark_wall_candidates();
        // The allowances are derived from the saved build positions and list.
        sim.derive_allowances();
        Ok(sim)
    }

    /// Reads a checkpoint file.
    pub fn load_checkpoint_path(
        path: impl AsRef<std::path::Path>,
        law: L,
    ) -> Result<Self, DemError> {
        Self::load_checkpoint(std::io::BufReader::new(std::fs::File::open(path)?), law)
    }
}
