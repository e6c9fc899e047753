//! The burst state machine, shared by the streaming detector and batch
//! detection (batch detection *is* streaming over the whole input).

use crate::config::{Activity, Attribution, CensoredPolicy, Clock, Comparison, GapConvention};
use crate::{BurstError, Config, MissingPolicy, Rational};

/// The times between a burst and the previous emitted burst of the same
/// segment, in ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wait {
    /// Quiet time: this start − previous end. Always exact (the previous
    /// burst's end and this one's start are never censored).
    pub quiet: i64,
    /// Inter-onset time: this start − previous start.
    pub inter_onset: i64,
    /// Peak-to-peak time.
    pub peak_to_peak: i64,
    /// Whether either neighbour is censored: the inter-onset and
    /// peak-to-peak times are then bounds, not observations.
    pub censored: bool,
}

/// One burst.
#[derive(Debug, Clone, PartialEq)]
pub struct Burst {
    /// Seconds per tick of every time below.
    pub time_base: Rational,
    /// Segment number (0-based, counted by the detector; a split on a
    /// missing value starts a new segment).
    pub segment: usize,
    /// Index within the segment of the first active sample.
    pub first_sample: u64,
    /// Index within the segment of the last active sample (inclusive).
    pub last_sample: u64,
    /// Start time, ticks (the first active sample's time).
    pub start: i64,
    /// End time, ticks (the end of the last active sample's interval).
    pub end: i64,
    /// Samples in the window `last_sample − first_sample + 1`, bridged quiet
    /// samples included.
    pub n_samples: u64,
    /// Missing samples inside the window (only under `TreatAsInactive`).
    pub n_missing: u64,
    /// Size: Σ (x_k − b)·Δt_k over the whole window, seconds × units of x.
    pub size: f64,
    /// Σ (x_k − b) over the window (units of x × samples).
    pub sum: f64,
    /// Largest value in the window.
    pub peak: f64,
    /// Time of the first sample holding the peak, ticks.
    pub peak_time: i64,
    /// Mean of x over the non-missing samples of the window.
    pub mean: f64,
    /// Active at, or not confirmed quiet since, the segment start.
    pub left_censored: bool,
    /// Active at, or not confirmed closed before, the segment end.
    pub right_censored: bool,
    /// Times to the previous emitted burst of the segment, if any.
    pub wait: Option<Wait>,
    /// The values over the window, when asked for (missing samples hold the
    /// baseline, so that size = Σ (profile − b)·Δt).
    pub profile: Option<Vec<f64>>,
}

impl Burst {
    /// Either flag.
    pub fn censored(&self) -> bool {
        self.left_censored || self.right_censored
    }
    /// Duration, ticks.
    pub fn duration_ticks(&self) -> i64 {
        self.end.saturating_sub(self.start)
    }
    /// Start, seconds.
    pub fn start_seconds(&self) -> f64 {
        self.time_base.seconds(self.start)
    }
    /// End, seconds.
    pub fn end_seconds(&self) -> f64 {
        self.time_base.seconds(self.end)
    }
    /// Duration, seconds.
    pub fn duration_seconds(&self) -> f64 {
        self.time_base.seconds(self.duration_ticks())
    }
    /// Peak time, seconds.
    pub fn peak_time_seconds(&self) -> f64 {
        self.time_base.seconds(self.peak_time)
    }
    /// Quiet time before this burst, seconds.
    pub fn quiet_before_seconds(&self) -> Option<f64> {
        self.wait.map(|w| self.time_base.seconds(w.quiet))
    }
}

/// What the detector reports when a segment ends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SegmentSummary {
    /// Segment number.
    pub segment: usize,
    /// Time of the first sample, ticks.
    pub start: i64,
    /// End of the last sample's interval, ticks.
    pub end: i64,
    /// Samples in the segment, missing ones included.
    pub n_samples: u64,
    /// Missing samples (under `TreatAsInactive`).
    pub n_missing: u64,
    /// Active samples (before merging).
    pub n_active: u64,
    /// Bursts emitted in this segment.
    pub n_bursts: u64,
    /// Active samples ignored because they fell in a lockout.
    pub n_locked_out: u64,
    /// Start of the first emitted burst − segment start: a censored
    /// (left-truncated) waiting time, not in the default statistics.
    pub leading_quiet: Option<i64>,
    /// Segment end − end of the last emitted burst (censored).
    pub trailing_quiet: Option<i64>,
}

/// Receives what a detector emits.
pub trait Sink {
    /// A closed burst.
    fn burst(&mut self, burst: Burst);
    /// A closed segment (ignored by default).
    fn segment(&mut self, _summary: SegmentSummary) {}
}

impl Sink for Vec<Burst> {
    fn burst(&mut self, burst: Burst) {
        self.push(burst);
    }
}

/// The result of a batch detection: every burst and every segment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detection {
    /// Bursts in time order.
    pub bursts: Vec<Burst>,
    /// One summary per segment.
    pub segments: Vec<SegmentSummary>,
}

impl Sink for Detection {
    fn burst(&mut self, burst: Burst) {
        self.bursts.push(burst);
    }
    fn segment(&mut self, summary: SegmentSummary) {
        self.segments.push(summary);
    }
}

impl Detection {
    /// Sizes of the uncensored bursts.
    pub fn sizes(&self) -> Vec<f64> {
        self.uncensored().map(|b| b.size).collect()
    }
    /// Durations (seconds) of the uncensored bursts.
    pub fn durations(&self) -> Vec<f64> {
        self.uncensored().map(Burst::duration_seconds).collect()
    }
    /// Quiet times (seconds) between consecutive bursts of a segment. They
    /// are exact observations even next to a censored burst.
    pub fn quiet_times(&self) -> Vec<f64> {
        self.bursts
            .iter()
            .filter_map(Burst::quiet_before_seconds)
            .collect()
    }
    /// The censored waits (seconds): for each segment whose last burst ended
    /// inside it, the quiet time from that end to the segment's end. That
    /// wait was still running when the record stopped, so it is known only
    /// to last at least this long: the input beside [`Detection::quiet_times`]
    /// of a survival estimate of the waits (the Kaplan–Meier estimate of
    /// `saltation-powerlaw`, `survival::Survival::kaplan_meier`).
    /// A segment that ends inside a burst, or holds none, adds nothing; the
    /// quiet before a segment's first burst is a different wait (for a first
    /// onset, or left-truncated) and is not here. Under
    /// [`CensoredPolicy::Drop`] a dropped last burst would be counted as
    /// quiet: use the default `Flag` policy.
    ///
    /// ```
    /// use saltation_bursts::{Activity, Config, Rational, detect_series};
    /// let dt = Rational::integer(1);
    /// // a burst, 2 s, a burst, then 5 s of quiet to the end
    /// let x = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    /// let d = detect_series(&Config::new(dt, Activity::level(0.5)), &x).unwrap();
    /// assert_eq!((d.quiet_times(), d.censored_quiet_times()), (vec![2.0], vec![5.0]));
    /// ```
    pub fn censored_quiet_times(&self) -> Vec<f64> {
        self.segments
            .iter()
            .filter_map(|seg| {
                let last = self.bursts.iter().rfind(|b| b.segment == seg.segment)?;
                let tail = seg.end.saturating_sub(last.end);
                (!last.right_censored && tail > 0).then(|| last.time_base.seconds(tail))
            })
            .collect()
    }
    /// Inter-onset times (seconds) whose neighbours are both uncensored.
    pub fn inter_onset_times(&self) -> Vec<f64> {
        self.waits(|w| w.inter_onset)
    }
    /// Peak-to-peak times (seconds) whose neighbours are both uncensored.
    pub fn peak_to_peak_times(&self) -> Vec<f64> {
        self.waits(|w| w.peak_to_peak)
    }
    /// The quiet time and the burst onsets of the whole detection, for the
    /// ratio estimate of the mean waiting time that stays defined on records
    /// too short for two bursts (see [`QuietExposure`]).
    ///
    /// Quiet time is every segment's span outside its bursts' windows (the
    /// censored stretches before the first and after the last burst
    /// included; bursts dropped by `min_duration` or `min_size` count as
    /// quiet, as their docs say). An onset is a burst that started inside
    /// its segment (not left-censored). `time_base` is the detector's
    /// [`Config::time_base`](crate::Config). Under
    /// [`CensoredPolicy::Drop`] the dropped censored bursts' time would
    /// count as quiet: use the default `Flag` policy for this figure.
    ///
    /// ```
    /// use saltation_bursts::{Activity, Config, Rational, detect_series};
    /// let dt = Rational::new(1, 10).unwrap();
    /// let cfg = Config::new(dt, Activity::level(0.5));
    /// // 10 samples of 0.1 s: quiet 0.3 s, a burst of 0.2 s, quiet 0.5 s.
    /// let x = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    /// let q = detect_series(&cfg, &x).unwrap().quiet_exposure(dt);
    /// assert!((q.quiet_seconds - 0.8).abs() < 1e-12);
    /// assert_eq!(q.onsets, 1);
    /// assert!((q.mean_wait().unwrap() - 0.8).abs() < 1e-12);
    /// ```
    pub fn quiet_exposure(&self, time_base: Rational) -> QuietExposure {
        QuietExposure {
            quiet_seconds: time_base.seconds(self.quiet_ticks()),
            onsets: self.bursts.iter().filter(|b| !b.left_censored).count(),
        }
    }
    /// Σ segment spans − Σ burst durations, ticks.
    fn quiet_ticks(&self) -> i64 {
        let span: i64 = self
            .segments
            .iter()
            .map(|seg| seg.end.saturating_sub(seg.start))
            .fold(0, i64::saturating_add);
        let busy: i64 = self
            .bursts
            .iter()
            .map(Burst::duration_ticks)
            .fold(0, i64::saturating_add);
        span.saturating_sub(busy).max(0)
    }
    /// [`quiet_exposure`](Self::quiet_exposure) split in two: `[first,
    /// between]`. `first` is the quiet time before each segment's first
    /// burst (the whole segment when it has none) and the onsets among those
    /// first bursts: the wait for a first onset, as from a bed at rest.
    /// `between` is the rest, the quiet time after each segment's first
    /// burst and the onsets after it: the wait between bursts. The two add
    /// up to `quiet_exposure`. A record that starts at rest measures mostly
    /// `first` when it is short, and the two need not be alike.
    ///
    /// ```
    /// use saltation_bursts::{detect_series, Activity, Config, Rational};
    /// let dt = Rational::new(1, 1).unwrap();
    /// let mut cfg = Config::new(dt, Activity::level(0.5));
    /// cfg.quiet_before_start = true;
    /// // quiet 3 s, a burst, quiet 1 s, a burst, quiet 1 s
    /// let x = [0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0];
    /// let [first, between] = detect_series(&cfg, &x).unwrap().quiet_exposure_split(dt);
    /// assert_eq!((first.quiet_seconds, first.onsets), (3.0, 1));
    /// assert_eq!((between.quiet_seconds, between.onsets), (2.0, 1));
    /// ```
    pub fn quiet_exposure_split(&self, time_base: Rational) -> [QuietExposure; 2] {
        let onsets = self.bursts.iter().filter(|b| !b.left_censored).count();
        let mut lead: i64 = 0;
        let mut first_onsets = 0;
        // Bursts come in segment order: one walk finds each segment's first.
        let mut next = self.bursts.iter().peekable();
        for seg in &self.segments {
            while next.next_if(|b| b.segment < seg.segment).is_some() {}
            match next.peek().filter(|b| b.segment == seg.segment) {
                Some(b) => {
                    lead = lead.saturating_add(b.start.saturating_sub(seg.start).max(0));
                    first_onsets += usize::from(!b.left_censored);
                }
                None => lead = lead.saturating_add(seg.end.saturating_sub(seg.start).max(0)),
            }
        }
        let first = QuietExposure {
            quiet_seconds: time_base.seconds(lead),
            onsets: first_onsets,
        };
        let between = QuietExposure {
            quiet_seconds: time_base.seconds(self.quiet_ticks().saturating_sub(lead).max(0)),
            onsets: onsets - first_onsets,
        };
        [first, between]
    }
    /// The onsets after each segment's first burst, as fractions of that
    /// segment's quiet time after its first burst: the input of
    /// [`LaplaceTrend::of`](crate::trend::LaplaceTrend::of), which asks
    /// whether the burst rate changes over the record (see [`crate::trend`]).
    ///
    /// For each segment with at least two bursts, the quiet time is counted
    /// from the end of its first burst (bursts dropped by `min_duration` or
    /// `min_size` count as quiet); the fraction of onset k is the quiet time
    /// up to it over the segment's whole quiet time after its first burst,
    /// the censored stretch after the last burst included. When the segment
    /// ends inside its last burst (no quiet after it), the quiet clock stopped
    /// at that burst's onset: it is left out and the others are measured
    /// against it. Fractions come in segment and time order. Under
    /// [`CensoredPolicy::Drop`] the dropped bursts' time would count as quiet
    /// (and a dropped first burst would move the clock's start): use the
    /// default `Flag` policy for this test.
    ///
    /// ```
    /// use saltation_bursts::{Activity, Config, Rational, detect_series};
    /// let dt = Rational::integer(1);
    /// // a burst, 2 s quiet, a burst, 6 s quiet, a burst, 2 s quiet
    /// let x = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    /// let d = detect_series(&Config::new(dt, Activity::level(0.5)), &x).unwrap();
    /// assert_eq!(d.onset_fractions(), vec![0.2, 0.8]);
    /// ```
    pub fn onset_fractions(&self) -> Vec<f64> {
        let mut out = Vec::new();
        let mut next = self.bursts.iter().peekable();
        let mut quiet = Vec::new();
        for seg in &self.segments {
            while next.next_if(|b| b.segment < seg.segment).is_some() {}
            let Some(first) = next.next_if(|b| b.segment == seg.segment) else {
                continue;
            };
            let (mut q, mut end) = (0i64, first.end);
            quiet.clear();
            while let Some(b) = next.next_if(|b| b.segment == seg.segment) {
                q = q.saturating_add(b.start.saturating_sub(end).max(0));
                quiet.push(q);
                end = b.end;
            }
            let tail = seg.end.saturating_sub(end).max(0);
            let total = if tail > 0 {
                q.saturating_add(tail)
            } else {
                quiet.pop().unwrap_or(0)
            };
            if total > 0 {
                out.extend(quiet.iter().map(|&k| k as f64 / total as f64));
            }
        }
        out
    }
    fn waits(&self, f: impl Fn(&Wait) -> i64) -> Vec<f64> {
        self.bursts
            .iter()
            .filter_map(|b| {
                b.wait
                    .filter(|w| !w.censored)
                    .map(|w| b.time_base.seconds(f(&w)))
            })
            .collect()
    }
    fn uncensored(&self) -> impl Iterator<Item = &Burst> {
        self.bursts.iter().filter(|b| !b.censored())
    }
}

/// Quiet time and burst onsets pooled over one or more records
/// ([`Detection::quiet_exposure`]; add records with `+=`).
///
/// `quiet_seconds / onsets` estimates the mean waiting time: for a
/// stationary record it converges to the mean quiet time between bursts
/// whatever their distribution (renewal-reward), and, unlike the mean of the
/// completed waits, it is defined for records holding fewer than two bursts
/// and uses their censored ends. For a finite record it is a ratio
/// estimate (biased by O(1/onsets)); with no onset it only bounds the wait
/// from below by the quiet time seen. For exponential waits it is the
/// maximum-likelihood estimate under right censoring.
///
/// ```
/// use saltation_bursts::QuietExposure;
/// let mut pooled = QuietExposure::default();
/// pooled += QuietExposure { quiet_seconds: 2.0, onsets: 1 };
/// pooled += QuietExposure { quiet_seconds: 4.0, onsets: 2 };
/// assert_eq!(pooled.mean_wait(), Some(2.0));
/// assert_eq!(QuietExposure { quiet_seconds: 5.0, onsets: 0 }.mean_wait(), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuietExposure {
    /// Total quiet time (s).
    pub quiet_seconds: f64,
    /// Bursts that started inside their record.
    pub onsets: usize,
}

impl QuietExposure {
    /// `quiet_seconds / onsets`; `None` without an onset.
    pub fn mean_wait(&self) -> Option<f64> {
        (self.onsets > 0).then(|| self.quiet_seconds / self.onsets as f64)
    }
}

impl std::ops::AddAssign for QuietExposure {
    fn add_assign(&mut self, other: QuietExposure) {
        self.quiet_seconds += other.quiet_seconds;
        self.onsets += other.onsets;
    }
}

/// Where a segment's samples are in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Times<'a> {
    /// Uniform clock: the first sample's time, ticks.
    Start(i64),
    /// Explicit timestamps, ticks, one per value.
    Timestamps(&'a [i64]),
}

/// One recording: values and their times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment<'a> {
    /// The samples.
    pub values: &'a [f64],
    /// Their times.
    pub times: Times<'a>,
}

impl<'a> Segment<'a> {
    /// Values on the uniform clock from tick `t0`.
    pub fn uniform(t0: i64, values: &'a [f64]) -> Segment<'a> {
        Segment {
            values,
            times: Times::Start(t0),
        }
    }
    /// Values with explicit timestamps (ticks).
    pub fn timestamps(times: &'a [i64], values: &'a [f64]) -> Segment<'a> {
        Segment {
            values,
            times: Times::Timestamps(times),
        }
    }
}

/// Batch detection over several segments: a [`Detector`] fed each segment
/// in turn. Errors with [`BurstError::EmptySeries`] when there is no sample
/// at all.
///
/// ```
/// use saltation_bursts::{detect, Activity, Config, Rational, Segment};
/// let cfg = Config::new(Rational::new(1, 30).unwrap(), Activity::increment(30.0));
/// let d = detect(&cfg, &[Segment::uniform(0, &[0.0, 0.0, 500.0, 0.0, 0.0])]).unwrap();
/// assert_eq!(d.bursts.len(), 1);
/// assert_eq!(d.bursts[0].n_samples, 1);
/// assert!((d.bursts[0].size - 500.0 / 30.0).abs() < 1e-12);
/// ```
pub fn detect(config: &Config, segments: &[Segment<'_>]) -> Result<Detection, BurstError> {
    if segments.iter().all(|s| s.values.is_empty()) {
        return Err(BurstError::EmptySeries);
    }
    let mut det = Detector::new(config.clone())?;
    let mut out = Detection::default();
    for s in segments {
        if s.values.is_empty() {
            continue;
        }
        match s.times {
            Times::Start(t0) => {
                det.set_time(t0)?;
                det.push_slice(s.values, &mut out)?;
            }
            Times::Timestamps(t) => det.push_slice_at(t, s.values, &mut out)?,
        }
        det.end_segment(&mut out);
    }
    Ok(out)
}

/// Batch detection of one uniform series starting at tick 0.
pub fn detect_series(config: &Config, values: &[f64]) -> Result<Detection, BurstError> {
    detect(config, &[Segment::uniform(0, values)])
}

/// A finalised sample: its interval, value and activity.
#[derive(Debug, Clone, Copy)]
struct Fin {
    t: i64,
    e: i64,
    x: f64,
    missing: bool,
    /// A hole follows: increments across it are not evaluated.
    hole_after: bool,
    active: bool,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    sum: f64,
    size: f64,
    n: u64,
    n_missing: u64,
    peak: f64,
    peak_time: i64,
    has_peak: bool,
}

impl Acc {
    #[inline]
    fn add(&mut self, f: &Fin, b: f64) {
        self.n += 1;
        if f.missing {
            self.n_missing += 1;
            return;
        }
        let v = f.x - b;
        self.sum += v;
        self.size += v * (f.e - f.t) as f64;
        if !self.has_peak || f.x > self.peak {
            self.peak = f.x;
            self.peak_time = f.t;
            self.has_peak = true;
        }
    }
    fn absorb(&mut self, o: &Acc) {
        self.sum += o.sum;
        self.size += o.size;
        self.n += o.n;
        self.n_missing += o.n_missing;
        if o.has_peak && (!self.has_peak || o.peak > self.peak) {
            self.peak = o.peak;
            self.peak_time = o.peak_time;
            self.has_peak = true;
        }
    }
    fn valid_sum_raw(&self, b: f64) -> f64 {
        // Σ x over valid samples = Σ (x − b) + b·n_valid.
        self.sum + b * (self.n - self.n_missing) as f64
    }
}

#[derive(Debug, Clone)]
struct Open {
    first: u64,
    start: i64,
    last: u64,
    last_start: i64,
    last_end: i64,
    acc: Acc,
    pending: Acc,
    profile_len: usize,
    left_censored: bool,
}

#[derive(Debug, Clone, Copy)]
struct Prev {
    start: i64,
    end: i64,
    peak_time: i64,
    censored: bool,
}

#[derive(Debug, Clone, Copy)]
struct Raw {
    t: i64,
    x: f64,
    missing: bool,
}

/// The streaming detector. Push samples (or chunks); closed bursts go to
/// the [`Sink`] as soon as they are known to be closed. Memory is O(1)
/// beyond the open burst's profile (kept only when asked for).
///
/// ```
/// use saltation_bursts::{Activity, Burst, Config, Detector, Rational};
/// let mut det = Detector::new(Config::new(Rational::integer(1), Activity::level(1.0))).unwrap();
/// let mut out: Vec<Burst> = Vec::new();
/// det.push_slice(&[0.0, 2.0, 3.0], &mut out).unwrap();
/// assert!(out.is_empty()); // still open
/// det.push(0.0, &mut out).unwrap();
/// assert_eq!(out.len(), 1); // closed by the quiet sample
/// assert_eq!((out[0].start, out[0].end, out[0].size), (1, 3, 5.0));
/// det.finish(&mut out);
/// ```
#[derive(Debug, Clone)]
pub struct Detector {
    cfg: Config,
    baseline: f64,
    limit: i64,
    min_duration: Option<i64>,
    lockout: Option<i64>,
    // Clock.
    next_t: i64,
    last_t: Option<i64>,
    // Segment.
    segment: usize,
    seg_open: bool,
    seg_start: i64,
    seg_n: u64,
    seg_missing: u64,
    seg_active: u64,
    seg_bursts: u64,
    seg_locked: u64,
    last_closed_end: Option<i64>,
    seg_first_burst_start: Option<i64>,
    seg_last_end: i64,
    fin_index: u64,
    // Lag slots.
    raw: Option<Raw>,
    inc: Option<Fin>,
    hyst_on: bool,
    // Merger.
    open: Option<Open>,
    prev: Option<Prev>,
    profile: Vec<f64>,
}

impl Detector {
    /// Validates `config` and builds an idle detector. A uniform clock
    /// starts at tick 0 (see [`Detector::set_time`]).
    pub fn new(config: Config) -> Result<Detector, BurstError> {
        config.validate()?;
        let baseline = config.baseline_value();
        let limit = config.gap_limit();
        let min_duration = config.min_duration.map(|d| d.ceil_ticks(config.time_base));
        let lockout = config.lockout.map(|d| d.ceil_ticks(config.time_base));
        Ok(Detector {
            cfg: config,
            baseline,
            limit,
            min_duration,
            lockout,
            next_t: 0,
            last_t: None,
            segment: 0,
            seg_open: false,
            seg_start: 0,
            seg_n: 0,
            seg_missing: 0,
            seg_active: 0,
            seg_bursts: 0,
            seg_locked: 0,
            last_closed_end: None,
            seg_first_burst_start: None,
            seg_last_end: 0,
            fin_index: 0,
            raw: None,
            inc: None,
            hyst_on: false,
            open: None,
            prev: None,
            profile: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Sets the time of the next sample on a uniform clock. Only between
    /// segments (before the first push or after [`Detector::end_segment`]).
    pub fn set_time(&mut self, t0: i64) -> Result<(), BurstError> {
        if !matches!(self.cfg.clock, Clock::Uniform { .. }) {
            return Err(BurstError::WrongClock("set_time needs a uniform clock"));
        }
        if self.seg_open {
            return Err(BurstError::WrongClock(
                "set_time is only allowed between segments",
            ));
        }
        self.next_t = t0;
        Ok(())
    }

    fn step(&self) -> Option<u64> {
        match self.cfg.clock {
            Clock::Uniform { step } => Some(step),
            Clock::Timestamps { .. } => None,
        }
    }

    /// Pushes one sample on a uniform clock.
    pub fn push(&mut self, x: f64, sink: &mut dyn Sink) -> Result<(), BurstError> {
        self.push_slice(&[x], sink)
    }

    /// Pushes samples on a uniform clock. On error, the samples before the
    /// offending one have been consumed and the detector is consistent.
    pub fn push_slice(&mut self, xs: &[f64], sink: &mut dyn Sink) -> Result<(), BurstError> {
        let Some(step) = self.step() else {
            return Err(BurstError::WrongClock(
                "push/push_slice need a uniform clock; use push_at",
            ));
        };
        let step_i = i64::try_from(step).map_err(|_| BurstError::Overflow("step"))?;
        let mut i = 0;
        while i < xs.len() {
            // Fast paths: idle inside an open segment, skip quiet samples.
            if self.seg_open {
                let done = if self.open.is_none() {
                    self.skip_quiet(&xs[i..], step_i)?
                } else {
                    self.extend_active(&xs[i..], step_i)
                };
                if done > 0 {
                    i += done;
                    continue;
                }
            }
            let x = xs[i];
            let t = self.next_t;
            let e = t
                .checked_add(step_i)
                .ok_or(BurstError::Overflow("uniform clock"))?;
            let missing = !x.is_finite();
            if missing {
                match self.cfg.missing {
                    MissingPolicy::Error => {
                        return Err(BurstError::MissingValue {
                            segment: self.segment,
                            index: self.seg_n,
                        });
                    }
                    MissingPolicy::SplitSegment => {
                        self.end_segment(sink);
                        self.next_t = e;
                        i += 1;
                        continue;
                    }
                    MissingPolicy::TreatAsInactive => {}
                }
            }
            self.next_t = e;
            self.begin_sample(t);
            self.activity(
                Fin {
                    t,
                    e,
                    x,
                    missing,
                    hole_after: false,
                    active: false,
                },
                sink,
            );
            i += 1;
        }
        Ok(())
    }

    /// Pushes one sample with an explicit timestamp (ticks).
    pub fn push_at(&mut self, t: i64, x: f64, sink: &mut dyn Sink) -> Result<(), BurstError> {
        let Clock::Timestamps {
            nominal_period,
            max_interval,
        } = self.cfg.clock
        else {
            return Err(BurstError::WrongClock(
                "push_at needs a timestamp clock; use push",
            ));
        };
        let period = i64::try_from(nominal_period).map_err(|_| BurstError::Overflow("period"))?;
        // Validate before touching any state.
        if let Some(prev) = self.last_t
            && t <= prev
        {
            return Err(BurstError::NonMonotone {
                segment: self.segment,
                index: self.seg_n,
                previous: prev,
                time: t,
            });
        }
        let missing = !x.is_finite();
        if missing && self.cfg.missing == MissingPolicy::Error {
            return Err(BurstError::MissingValue {
                segment: self.segment,
                index: self.seg_n,
            });
        }
        let mut hole = false;
        if let (Some(r), Some(m)) = (self.raw, max_interval) {
            let interval = t.saturating_sub(r.t);
            if interval as u128 > u128::from(m) {
                if self.cfg.missing == MissingPolicy::Error {
                    return Err(BurstError::Hole {
                        segment: self.segment,
                        index: self.seg_n,
                        interval,
                        max_interval: m,
                    });
                }
                hole = true;
            }
        }
        t.checked_add(period)
            .ok_or(BurstError::Overflow("timestamp + period"))?;
        self.last_t = Some(t);
        let split = self.cfg.missing == MissingPolicy::SplitSegment;
        if split && (hole || missing) {
            // The hole or the missing sample ends the segment.
            self.end_segment(sink);
            self.last_t = Some(t);
            if missing {
                return Ok(());
            }
        } else if let Some(r) = self.raw.take() {
            let e = if hole { r.t + period } else { t };
            self.activity(
                Fin {
                    t: r.t,
                    e,
                    x: r.x,
                    missing: r.missing,
                    hole_after: hole,
                    active: false,
                },
                sink,
            );
        }
        self.begin_sample(t);
        self.raw = Some(Raw { t, x, missing });
        Ok(())
    }

    /// Pushes samples with explicit timestamps (ticks).
    pub fn push_slice_at(
        &mut self,
        times: &[i64],
        xs: &[f64],
        sink: &mut dyn Sink,
    ) -> Result<(), BurstError> {
        if times.len() != xs.len() {
            return Err(BurstError::LengthMismatch {
                what: "timestamps",
                got: times.len(),
                expected: xs.len(),
            });
        }
        for (&t, &x) in times.iter().zip(xs) {
            self.push_at(t, x, sink)?;
        }
        Ok(())
    }

    /// Ends the current segment: flushes the lag slots, closes the open
    /// burst (censored unless confirmed closed) and emits the segment
    /// summary. Nothing happens if no sample was pushed since the last end.
    pub fn end_segment(&mut self, sink: &mut dyn Sink) {
        if let Some(r) = self.raw.take() {
            let period = match self.cfg.clock {
                Clock::Timestamps { nominal_period, .. } => nominal_period as i64,
                Clock::Uniform { step } => step as i64,
            };
            self.activity(
                Fin {
                    t: r.t,
                    e: r.t + period,
                    x: r.x,
                    missing: r.missing,
                    hole_after: true,
                    active: false,
                },
                sink,
            );
        }
        if let Some(f) = self.inc.take() {
            self.merge(f, sink);
        }
        if matches!(self.cfg.clock, Clock::Timestamps { .. }) {
            // A new segment may restart its own clock.
            self.last_t = None;
        }
        if !self.seg_open {
            return;
        }
        if let Some(o) = self.open.take() {
            let trail = match self.cfg.merge.convention {
                GapConvention::QuietDuration => self.seg_last_end.saturating_sub(o.last_end),
                GapConvention::OnsetDifference => self.seg_last_end.saturating_sub(o.last_start),
            };
            let right = o.last + 1 == self.fin_index || trail <= self.limit;
            self.close(o, right, sink);
        }
        let summary = SegmentSummary {
            segment: self.segment,
            start: self.seg_start,
            end: self.seg_last_end,
            n_samples: self.seg_n,
            n_missing: self.seg_missing,
            n_active: self.seg_active,
            n_bursts: self.seg_bursts,
            n_locked_out: self.seg_locked,
            leading_quiet: self
                .seg_first_burst_start
                .map(|s| s.saturating_sub(self.seg_start)),
            trailing_quiet: self.prev.map(|p| self.seg_last_end.saturating_sub(p.end)),
        };
        sink.segment(summary);
        self.segment += 1;
        self.seg_open = false;
        self.prev = None;
        self.hyst_on = false;
    }

    /// Ends the stream (same as [`Detector::end_segment`]).
    pub fn finish(&mut self, sink: &mut dyn Sink) {
        self.end_segment(sink);
    }

    /// Consumes the leading quiet samples of `xs` while no burst is open
    /// (uniform clock, segment open); returns how many. Same effect as
    /// feeding them one by one.
    #[inline]
    fn skip_quiet(&mut self, xs: &[f64], step: i64) -> Result<usize, BurstError> {
        let advance = |n: usize, t: i64| {
            (n as i64)
                .checked_mul(step)
                .and_then(|a| a.checked_add(t))
                .ok_or(BurstError::Overflow("uniform clock"))
        };
        const NEG: f64 = f64::NEG_INFINITY;
        match self.cfg.activity {
            Activity::Level {
                threshold: l,
                comparison: c,
            }
            | Activity::Hysteresis {
                high: l, enter: c, ..
            } => {
                if self.hyst_on {
                    return Ok(0);
                }
                let n = match c {
                    Comparison::Greater => quiet_run(xs, |v| (v <= l) & (v > NEG)),
                    Comparison::GreaterOrEqual => quiet_run(xs, |v| (v < l) & (v > NEG)),
                };
                if n > 0 {
                    let t = advance(n, self.next_t)?;
                    self.next_t = t;
                    self.seg_n += n as u64;
                    self.fin_index += n as u64;
                    self.seg_last_end = t;
                }
                Ok(n)
            }
            Activity::Increment {
                threshold: th,
                comparison: c,
                ..
            } => {
                let Some(p) = self.inc else { return Ok(0) };
                if p.active || p.missing || p.hole_after {
                    return Ok(0);
                }
                // Jumps must be finite and within θ; NaN/∞ fail both tests.
                let n = match c {
                    Comparison::Greater => quiet_jump_run(p.x, xs, |d| d.abs() <= th),
                    Comparison::GreaterOrEqual => quiet_jump_run(p.x, xs, |d| d.abs() < th),
                };
                if n > 0 {
                    // The pending sample and xs[..n-1] are final and quiet;
                    // xs[n-1] becomes the pending sample.
                    let t_last = advance(n - 1, self.next_t)?;
                    let e_last = advance(1, t_last)?;
                    self.next_t = e_last;
                    self.seg_n += n as u64;
                    self.fin_index += n as u64;
                    self.seg_last_end = t_last;
                    self.inc = Some(Fin {
                        t: t_last,
                        e: e_last,
                        x: xs[n - 1],
                        missing: false,
                        hole_after: false,
                        active: false,
                    });
                }
                Ok(n)
            }
        }
    }

    /// Level rule with a burst open whose last sample was active: consumes
    /// the leading active samples of `xs` with exactly the arithmetic of
    /// the per-sample path; returns how many.
    #[inline]
    fn extend_active(&mut self, xs: &[f64], step: i64) -> usize {
        let Activity::Level {
            threshold: l,
            comparison: c,
        } = self.cfg.activity
        else {
            return 0;
        };
        let Some(o) = self.open.as_mut() else {
            return 0;
        };
        // Consecutive active samples merge iff their separation (0 ticks
        // quiet, or `step` ticks onset difference) does not exceed the gap.
        let consecutive = match self.cfg.merge.convention {
            GapConvention::QuietDuration => 0,
            GapConvention::OnsetDifference => step,
        };
        if consecutive > self.limit {
            return 0;
        }
        if o.pending.n != 0 {
            return self.extend_quiet(xs, step, l, c);
        }
        // Stay clear of clock overflow: leave that to the checked path.
        if (xs.len() as i64)
            .checked_mul(step)
            .and_then(|a| a.checked_add(self.next_t))
            .is_none()
        {
            return 0;
        }
        let (b, dt) = (self.baseline, step as f64);
        let keep = self.cfg.keep_profile;
        let profile = &mut self.profile;
        let acc = &mut o.acc;
        let mut t = self.next_t;
        let mut n = 0usize;
        for &v in xs {
            let active = match c {
                Comparison::Greater => v > l,
                Comparison::GreaterOrEqual => v >= l,
            } && v.is_finite();
            if !active {
                break;
            }
            acc.n += 1;
            let d = v - b;
            acc.sum += d;
            acc.size += d * dt;
            if v > acc.peak {
                acc.peak = v;
                acc.peak_time = t;
            }
            if keep {
                profile.push(v);
            }
            t += step;
            n += 1;
        }
        if n > 0 {
            o.last += n as u64;
            o.last_start = t - step;
            o.last_end = t;
            o.profile_len = profile.len();
            self.next_t = t;
            self.seg_n += n as u64;
            self.fin_index += n as u64;
            self.seg_active += n as u64;
            self.seg_last_end = t;
        }
        n
    }

    /// Level rule with a burst open and bridging: consumes the leading
    /// quiet samples of `xs` that cannot yet close the burst, with exactly
    /// the arithmetic of the per-sample path; returns how many.
    #[inline]
    fn extend_quiet(&mut self, xs: &[f64], step: i64, l: f64, c: Comparison) -> usize {
        let Some(o) = self.open.as_mut() else {
            return 0;
        };
        let reference = match self.cfg.merge.convention {
            GapConvention::QuietDuration => o.last_end,
            GapConvention::OnsetDifference => o.last_start,
        };
        // Sample j (from 0) may be bridged while
        // next_t + (j + 1)·step − reference <= limit.
        let room = (i128::from(self.limit) + i128::from(reference) - i128::from(self.next_t))
            / i128::from(step);
        let kmax = usize::try_from(room.clamp(0, xs.len() as i128)).unwrap_or(0);
        const NEG: f64 = f64::NEG_INFINITY;
        let n = match c {
            Comparison::Greater => quiet_run(&xs[..kmax], |v| (v <= l) & (v > NEG)),
            Comparison::GreaterOrEqual => quiet_run(&xs[..kmax], |v| (v < l) & (v > NEG)),
        };
        if n == 0 {
            return 0;
        }
        let (b, dt) = (self.baseline, step as f64);
        let keep = self.cfg.keep_profile;
        let acc = &mut o.pending;
        let mut t = self.next_t;
        for &v in &xs[..n] {
            acc.n += 1;
            let d = v - b;
            acc.sum += d;
            acc.size += d * dt;
            if !acc.has_peak || v > acc.peak {
                acc.peak = v;
                acc.peak_time = t;
                acc.has_peak = true;
            }
            t += step;
        }
        if keep {
            self.profile.extend_from_slice(&xs[..n]);
        }
        self.next_t = t;
        self.seg_n += n as u64;
        self.fin_index += n as u64;
        self.seg_last_end = t;
        n
    }

    fn begin_sample(&mut self, t: i64) {
        if !self.seg_open {
            self.seg_open = true;
            self.seg_start = t;
            self.seg_n = 0;
            self.seg_missing = 0;
            self.seg_active = 0;
            self.seg_bursts = 0;
            self.seg_locked = 0;
            self.last_closed_end = None;
            self.seg_first_burst_start = None;
            self.fin_index = 0;
            self.prev = None;
        }
        self.seg_n += 1;
    }

    /// Activity stage: decides `active` (with a one-sample lag for the
    /// increment rule) and forwards to the merger.
    #[inline]
    fn activity(&mut self, mut f: Fin, sink: &mut dyn Sink) {
        match self.cfg.activity {
            Activity::Level {
                threshold,
                comparison,
            } => {
                f.active = !f.missing && comparison.holds(f.x, threshold);
                self.merge(f, sink);
            }
            Activity::Hysteresis {
                high,
                low,
                enter,
                stay,
            } => {
                let on = !f.missing
                    && if self.hyst_on {
                        stay.holds(f.x, low)
                    } else {
                        enter.holds(f.x, high)
                    };
                self.hyst_on = on;
                f.active = on;
                self.merge(f, sink);
            }
            Activity::Increment {
                threshold,
                comparison,
                attribution,
            } => {
                if let Some(mut p) = self.inc.take() {
                    if !p.missing && !f.missing && !p.hole_after {
                        let d = f.x - p.x;
                        if comparison.holds(d.abs(), threshold) {
                            let (later, earlier) = match attribution {
                                Attribution::HighSide => (d >= 0.0, d < 0.0),
                                Attribution::Later => (true, false),
                                Attribution::Earlier => (false, true),
                                Attribution::Both => (true, true),
                            };
                            f.active |= later;
                            p.active |= earlier;
                        }
                    }
                    self.merge(p, sink);
                }
                self.inc = Some(f);
            }
        }
    }

    /// Merger: extends, bridges, opens and closes bursts.
    fn merge(&mut self, mut f: Fin, sink: &mut dyn Sink) {
        if f.active && self.open.is_none() && self.locked_out(f.t) {
            f.active = false;
            self.seg_locked += 1;
        }
        let idx = self.fin_index;
        self.fin_index += 1;
        self.seg_last_end = f.e;
        if f.missing {
            self.seg_missing += 1;
        }
        let b = self.baseline;
        let keep_profile = self.cfg.keep_profile;
        let onset = self.cfg.merge.convention == GapConvention::OnsetDifference;
        if f.active {
            self.seg_active += 1;
            if let Some(mut o) = self.open.take() {
                let q = if onset {
                    f.t.saturating_sub(o.last_start)
                } else {
                    f.t.saturating_sub(o.last_end)
                };
                if q > self.limit {
                    self.close(o, false, sink);
                    if self.locked_out(f.t) {
                        self.seg_active -= 1;
                        self.seg_locked += 1;
                        return;
                    }
                } else {
                    let p = o.pending;
                    o.acc.absorb(&p);
                    o.pending = Acc::default();
                    o.acc.add(&f, b);
                    o.last = idx;
                    o.last_start = f.t;
                    o.last_end = f.e;
                    if keep_profile {
                        self.profile.push(if f.missing { b } else { f.x });
                        o.profile_len = self.profile.len();
                    }
                    self.open = Some(o);
                    return;
                }
            }
            // Open a new burst.
            let lead = if onset {
                f.t.saturating_sub(self.seg_start)
                    .saturating_add(self.period())
            } else {
                f.t.saturating_sub(self.seg_start)
            };
            let left = !(self.cfg.quiet_before_start && self.segment == 0)
                && (idx == 0 || lead <= self.limit);
            let mut acc = Acc::default();
            acc.add(&f, b);
            self.profile.clear();
            if keep_profile {
                self.profile.push(f.x);
            }
            self.open = Some(Open {
                first: idx,
                start: f.t,
                last: idx,
                last_start: f.t,
                last_end: f.e,
                acc,
                pending: Acc::default(),
                profile_len: self.profile.len(),
                left_censored: left,
            });
        } else if let Some(o) = self.open.as_mut() {
            o.pending.add(&f, b);
            if keep_profile {
                self.profile.push(if f.missing { b } else { f.x });
            }
            let q = if onset {
                f.e.saturating_sub(o.last_start)
            } else {
                f.e.saturating_sub(o.last_end)
            };
            if q > self.limit {
                let o = self.open.take().expect("checked above");
                self.close(o, false, sink);
            }
        }
    }

    /// Whether a sample at `t` falls in the lockout after the last closed burst.
    fn locked_out(&self, t: i64) -> bool {
        matches!((self.lockout, self.last_closed_end), (Some(l), Some(end)) if t.saturating_sub(end) < l)
    }

    fn period(&self) -> i64 {
        match self.cfg.clock {
            Clock::Uniform { step } => step as i64,
            Clock::Timestamps { nominal_period, .. } => nominal_period as i64,
        }
    }

    fn close(&mut self, o: Open, right_censored: bool, sink: &mut dyn Sink) {
        self.last_closed_end = Some(o.last_end);
        let tb = self.cfg.time_base;
        let acc = o.acc;
        let duration = o.last_end.saturating_sub(o.start);
        let size = acc.size * tb.num() as f64 / tb.den() as f64;
        let censored = o.left_censored || right_censored;
        let dropped = self.min_duration.is_some_and(|m| duration < m)
            || self.cfg.min_size.is_some_and(|m| size < m)
            || (censored && self.cfg.censored == CensoredPolicy::Drop);
        let profile = if self.cfg.keep_profile {
            self.profile.truncate(o.profile_len);
            Some(std::mem::take(&mut self.profile))
        } else {
            None
        };
        if dropped {
            return;
        }
        let wait = self.prev.map(|p| Wait {
            quiet: o.start.saturating_sub(p.end),
            inter_onset: o.start.saturating_sub(p.start),
            peak_to_peak: acc.peak_time.saturating_sub(p.peak_time),
            censored: p.censored || censored,
        });
        let n_valid = acc.n - acc.n_missing;
        let burst = Burst {
            time_base: tb,
            segment: self.segment,
            first_sample: o.first,
            last_sample: o.last,
            start: o.start,
            end: o.last_end,
            n_samples: acc.n,
            n_missing: acc.n_missing,
            size,
            sum: acc.sum,
            peak: acc.peak,
            peak_time: acc.peak_time,
            mean: acc.valid_sum_raw(self.baseline) / n_valid as f64,
            left_censored: o.left_censored,
            right_censored,
            wait,
            profile,
        };
        self.prev = Some(Prev {
            start: o.start,
            end: o.last_end,
            peak_time: acc.peak_time,
            censored,
        });
        if self.seg_first_burst_start.is_none() {
            self.seg_first_burst_start = Some(o.start);
        }
        self.seg_bursts += 1;
        sink.burst(burst);
    }
}

/// Length of the leading run of `xs` for which `quiet` holds: blocks of 64
/// are tested without early exit, so that the test vectorises.
#[inline]
fn quiet_run(xs: &[f64], quiet: impl Fn(f64) -> bool) -> usize {
    const B: usize = 64;
    let mut base = 0;
    for block in xs.chunks_exact(B) {
        if !block.iter().fold(true, |a, &v| a & quiet(v)) {
            break;
        }
        base += B;
    }
    xs[base..]
        .iter()
        .position(|&v| !quiet(v))
        .map_or(xs.len(), |p| base + p)
}

/// Length of the leading run of `xs` whose jumps from the previous sample
/// (`prev` before the first) are quiet.
#[inline]
fn quiet_jump_run(prev: f64, xs: &[f64], quiet: impl Fn(f64) -> bool) -> usize {
    const B: usize = 64;
    let Some(&first) = xs.first() else { return 0 };
    if !quiet(first - prev) {
        return 0;
    }
    let mut base = 1;
    while base + B <= xs.len() {
        let (prevs, cur) = (&xs[base - 1..base - 1 + B], &xs[base..base + B]);
        if !cur
            .iter()
            .zip(prevs)
            .fold(true, |a, (&c, &p)| a & quiet(c - p))
        {
            break;
        }
        base += B;
    }
    while base < xs.len() && quiet(xs[base] - xs[base - 1]) {
        base += 1;
    }
    base
}
