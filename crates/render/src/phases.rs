//! Where a render's time goes, phase by phase, for `render --stats`.
//!
//! The render loop is generic over a `Clock`: `NoClock`, a zero-sized type whose calls
//! compile to nothing, for ordinary renders, and `PhaseTimer` for renders that report
//! their phases. Neither changes what is computed (the clock is read, never consulted), so
//! images are bit-identical with and without timing.
//!
//! Reading [`Instant`] costs ~30 ns on the machine the figures of `docs/performance.md` come
//! from, a tenth of a shadow ray: timing every ray of the default render would add ~3 s of
//! thread time and shift the shares it measures. So `PhaseTimer` times in two levels:
//!
//! - **everything outside packets** (a tile's setup, the film writes after a block) and
//!   **every packet's duration** (one packet is one sample index of a block of up to 32
//!   pixels: its camera rays and the paths they start) are read directly, a few clock
//!   reads per 32 paths;
//! - **one packet in [`SAMPLED_PACKETS`]** is timed phase by phase, reading the clock at
//!   every change of phase (camera traversal, each shadow ray, each bounce, shading, film).
//!   Every packet's duration is then split in the proportions the timed packets show: the
//!   ratio estimate `phase = Σ packets × Σ timed phase / Σ timed packets`.
//!
//! Each interval between two reads holds one read's own cost, measured once per render
//! (the fastest of a few batches of reads) and subtracted from every interval (down to 0): a
//! timed packet reads the clock ~8 times per path, which would otherwise add ~8 × 45 ns to
//! a path of ~2 µs of thread time and lean the split towards the phases read most often.
//!
//! Which packets are timed depends only on their position in their tile (a counter that
//! rotates through the tile's blocks from one sample index to the next), never on the
//! clock, so the choice is the same on every run and for every thread count; the times are
//! not (they are wall-clock times, summed over threads).

use std::fmt;
use std::ops::AddAssign;
use std::time::Instant;

/// One packet in this many is timed phase by phase. At 32 all the clock reads of the
/// default render cost ~0.5 % of it (4.2 M reads × 30 ns; too little to see against the
/// ±2 % spread of its times, `docs/performance.md`), and it still times 12 288 packets,
/// spread over every tile.
pub const SAMPLED_PACKETS: u32 = 32;

/// A phase of the render loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Generating camera rays and finding their first hits (packet traversal and the hit
    /// records).
    Camera,
    /// Any-hit rays: shadow rays towards lights and ambient-occlusion probes.
    Shadow,
    /// Closest-hit rays after a bounce (diffuse, glossy, mirror, glass).
    Bounce,
    /// Everything else a sample computes: light and BSDF sampling and evaluation, the sky,
    /// Russian roulette, the debug views' colours.
    Shading,
    /// Writing pixels (colour and AOVs) into the film.
    Film,
    /// The rest of the tile loop: tile setup, the per-pixel shifts of the sample sequence,
    /// what a packet does after its last ray's sample.
    Other,
}

impl Phase {
    /// Every phase, in the order reports list them.
    pub const ALL: [Phase; 6] = [
        Phase::Camera,
        Phase::Shadow,
        Phase::Bounce,
        Phase::Shading,
        Phase::Film,
        Phase::Other,
    ];

    /// The phase's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Camera => "camera rays",
            Phase::Shadow => "shadow rays (any-hit)",
            Phase::Bounce => "bounce rays",
            Phase::Shading => "shading (BSDF, lights)",
            Phase::Film => "film",
            Phase::Other => "other",
        }
    }
}

/// Raw phase times of tiles, in nanoseconds, summed over the tiles (and so over threads):
/// see the [module](self) for how [`PhaseTimes::seconds`] estimates each phase from them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PhaseTimes {
    /// Time read directly outside packets, per phase (indexed like [`Phase::ALL`]).
    direct: [u64; 6],
    /// Time of the phase-by-phase timed packets, per phase.
    timed: [u64; 6],
    /// Duration of all packets, timed or not.
    packets: u64,
    /// Packets timed phase by phase, and all packets.
    timed_packets: u64,
    all_packets: u64,
    /// The cost of one clock read subtracted from every interval, in nanoseconds.
    read_ns: u64,
}

impl PhaseTimes {
    /// Estimated seconds spent in `phase`, summed over threads.
    pub fn seconds(&self, phase: Phase) -> f64 {
        let i = phase as usize;
        let timed: u64 = self.timed.iter().sum();
        let in_packets = if timed > 0 {
            self.packets as f64 * self.timed[i] as f64 / timed as f64
        } else if phase == Phase::Other {
            // No packet was timed (none was rendered, or a clock that never advanced):
            // the packets' time is not attributed to any phase.
            self.packets as f64
        } else {
            0.0
        };
        (self.direct[i] as f64 + in_packets) * 1e-9
    }

    /// Seconds of all tiles, summed over threads: the sum of every phase.
    pub fn total_seconds(&self) -> f64 {
        (self.direct.iter().sum::<u64>() + self.packets) as f64 * 1e-9
    }

    /// Packets timed phase by phase, and packets rendered.
    pub fn packets(&self) -> (u64, u64) {
        (self.timed_packets, self.all_packets)
    }

    /// The cost of one clock read, in nanoseconds, as measured and subtracted.
    pub fn read_ns(&self) -> u64 {
        self.read_ns
    }
}

impl AddAssign for PhaseTimes {
    fn add_assign(&mut self, o: Self) {
        for i in 0..6 {
            self.direct[i] += o.direct[i];
            self.timed[i] += o.timed[i];
        }
        self.packets += o.packets;
        self.timed_packets += o.timed_packets;
        self.all_packets += o.all_packets;
        self.read_ns = self.read_ns.max(o.read_ns);
    }
}

impl fmt::Display for PhaseTimes {
    /// The phases as a table: phase, seconds summed over threads, share of all tiles' time.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let total = self.total_seconds();
        let (timed, all) = self.packets();
        writeln!(
            f,
            "  Render phases (thread seconds; {timed} of {all} packets timed phase by phase,"
        )?;
        writeln!(f, "  less {} ns per clock read)", self.read_ns)?;
        writeln!(f, "    {:<34}{:>10}{:>8}", "phase", "seconds", "share")?;
        for phase in Phase::ALL {
            let s = self.seconds(phase);
            let share = if total > 0.0 { 100.0 * s / total } else { 0.0 };
            writeln!(f, "    {:<34}{s:>10.3}{share:>7.1}%", phase.name())?;
        }
        writeln!(f, "    {:<34}{total:>10.3}{:>7.1}%", "all tiles", 100.0)
    }
}

/// Told of the render loop's phases (see the [module](self)). Every call is a point in
/// time: the time since the previous point belongs to the phase the call names.
pub(crate) trait Clock {
    /// What a tile's clock gathered.
    type Times: Default + Send + Merge;
    /// Measures what the clocks of one render share (the cost of a read), once per render.
    fn calibrate() -> u64;
    /// A tile's clock, given [`Clock::calibrate`]'s figure.
    fn new(calibration: u64) -> Self;
    /// The tile begins.
    fn start(&mut self);
    /// A packet begins (the time before it is [`Phase::Other`]).
    fn begin_packet(&mut self);
    /// The packet that began last ends.
    fn end_packet(&mut self);
    /// The time since the last point was spent in `phase` (read inside a packet only when
    /// the packet is timed phase by phase).
    fn lap(&mut self, phase: Phase);
    /// The tile ends (the time since the last point is [`Phase::Other`]).
    fn finish(self) -> Self::Times;
}

/// Sums of what tiles' clocks gathered.
pub(crate) trait Merge {
    /// Adds `other` to `self`.
    fn merge(&mut self, other: Self);
}

impl Merge for PhaseTimes {
    fn merge(&mut self, other: Self) {
        *self += other;
    }
}

/// The clock of ordinary renders: nothing, at no cost.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct NoClock;

/// What [`NoClock`] gathers: nothing.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct NoTimes;

impl Merge for NoTimes {
    #[inline(always)]
    fn merge(&mut self, _: Self) {}
}

impl Clock for NoClock {
    type Times = NoTimes;
    #[inline(always)]
    fn calibrate() -> u64 {
        0
    }
    #[inline(always)]
    fn new(_: u64) -> Self {
        NoClock
    }
    #[inline(always)]
    fn start(&mut self) {}
    #[inline(always)]
    fn begin_packet(&mut self) {}
    #[inline(always)]
    fn end_packet(&mut self) {}
    #[inline(always)]
    fn lap(&mut self, _: Phase) {}
    #[inline(always)]
    fn finish(self) -> NoTimes {
        NoTimes
    }
}

/// The clock of `--stats` renders: one per tile.
#[derive(Debug)]
pub(crate) struct PhaseTimer {
    times: PhaseTimes,
    /// The last point in time read.
    last: Instant,
    /// When the current packet began, if one has.
    packet: Option<Instant>,
    /// Whether the current packet is timed phase by phase.
    timed: bool,
    /// Packets begun in this tile.
    count: u32,
    /// Sum of the current packet's intervals, if it is timed.
    packet_sum: u64,
}

impl PhaseTimer {
    /// Reads the clock: the time since the last point, in nanoseconds, less the cost of
    /// one read.
    #[inline]
    fn read(&mut self) -> (Instant, u64) {
        let now = Instant::now();
        let ns = now.duration_since(self.last).as_nanos() as u64;
        self.last = now;
        (now, ns.saturating_sub(self.times.read_ns))
    }
}

impl Clock for PhaseTimer {
    type Times = PhaseTimes;

    /// The fastest of 5 batches of 200 reads (~50 µs in all), per read.
    fn calibrate() -> u64 {
        (0..5)
            .map(|_| {
                let start = Instant::now();
                let mut last = start;
                for _ in 0..200 {
                    last = std::hint::black_box(Instant::now());
                }
                last.duration_since(start).as_nanos() as u64 / 200
            })
            .min()
            .unwrap_or(0)
    }

    fn new(read_ns: u64) -> Self {
        Self {
            times: PhaseTimes {
                read_ns,
                ..PhaseTimes::default()
            },
            last: Instant::now(),
            packet: None,
            timed: false,
            count: 0,
            packet_sum: 0,
        }
    }

    fn start(&mut self) {
        self.last = Instant::now();
    }

    #[inline]
    fn begin_packet(&mut self) {
        let (now, ns) = self.read();
        self.times.direct[Phase::Other as usize] += ns;
        self.packet = Some(now);
        // Rotates through the blocks of a tile from one sample index to the next: with 8
        // blocks per tile and N = 32, packet c = 8s + b is timed when (c + c/N) % N = 0.
        let c = self.count;
        self.timed = (c + c / SAMPLED_PACKETS).is_multiple_of(SAMPLED_PACKETS);
        self.count += 1;
        self.times.all_packets += 1;
        self.times.timed_packets += u64::from(self.timed);
        self.packet_sum = 0;
    }

    #[inline]
    fn end_packet(&mut self) {
        let Some(begun) = self.packet.take() else {
            return;
        };
        let (now, ns) = self.read();
        self.times.packets += if self.timed {
            self.times.timed[Phase::Other as usize] += ns;
            self.packet_sum + ns
        } else {
            // One read's cost lies between the packet's first and last read.
            (now.duration_since(begun).as_nanos() as u64).saturating_sub(self.times.read_ns)
        };
        self.timed = false;
    }

    #[inline]
    fn lap(&mut self, phase: Phase) {
        match self.packet {
            Some(_) if self.timed => {
                let (_, ns) = self.read();
                self.times.timed[phase as usize] += ns;
                self.packet_sum += ns;
            }
            Some(_) => {}
            None => {
                let (_, ns) = self.read();
                self.times.direct[phase as usize] += ns;
            }
        }
    }

    fn finish(mut self) -> PhaseTimes {
        self.end_packet();
        self.lap(Phase::Other);
        self.times
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Packet time is split in the timed packets' proportions; direct time is added as it
    /// is; the phases sum to the total.
    #[test]
    fn ratio_estimate() {
        let mut t = PhaseTimes {
            packets: 1000,
            ..PhaseTimes::default()
        };
        t.timed[Phase::Camera as usize] = 30;
        t.timed[Phase::Shadow as usize] = 10;
        t.direct[Phase::Film as usize] = 500;
        // Nanoseconds times 1e-9: equal up to one rounding.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b;
        assert!(close(t.seconds(Phase::Camera), 750e-9));
        assert!(close(t.seconds(Phase::Shadow), 250e-9));
        assert!(close(t.seconds(Phase::Film), 500e-9));
        let sum: f64 = Phase::ALL.iter().map(|&p| t.seconds(p)).sum();
        assert!((sum - t.total_seconds()).abs() < 1e-15);
    }

    /// Packets are timed one in SAMPLED_PACKETS, and through all 8 blocks of a tile as the
    /// sample index advances.
    #[test]
    fn timed_packets_rotate_through_blocks() {
        let mut clock = PhaseTimer::new(PhaseTimer::calibrate());
        clock.start();
        let mut blocks = Vec::new();
        for c in 0..8 * 64 {
            clock.begin_packet();
            if clock.timed {
                blocks.push(c % 8);
            }
            clock.lap(Phase::Camera);
            clock.end_packet();
        }
        let times = clock.finish();
        assert_eq!(times.packets(), (16, 512));
        let mut seen = blocks.clone();
        seen.sort();
        seen.dedup();
        assert_eq!(seen, (0..8).collect::<Vec<_>>(), "{blocks:?}");
    }
}
