//! The amplitude envelope of the angle of attack: the per-cycle peaks (and troughs) of α_t(t)
//! along a densely sampled fitted flight.
//!
//! The epicyclic motion of a symmetric body is the sum of two rotating arms, `α_t` oscillating
//! between `|K_f − K_s|` and `K_f + K_s` (Murphy, BRL Report 1216, 1963; McCoy, *Modern Exterior
//! Ballistics*, 1999, ch. 10). The peaks trace the growth or decay of the larger amplitude — the
//! "amplitude-growth" view of the range literature; the troughs trace the difference of the arms.
//!
//! Each extremum is located on the sample grid and refined by the vertex of the parabola through
//! the sample and its two neighbours (error O(h³) in time for a smooth curve). Extrema whose
//! prominence is below [`MIN_PROMINENCE_RAD`] (numerical ripple on a nearly circular motion) are
//! dropped.

use super::FlightSample;

/// Smallest rise of a peak above its neighbouring troughs (and fall of a trough below its
/// neighbouring peaks) that counts as a cycle, rad (1e-5 rad ≈ 0.0006°, far below shadowgraph
/// precision but above integration noise).
pub const MIN_PROMINENCE_RAD: f64 = 1e-5;

/// One extremum of α_t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// Time, s.
    pub t_s: f64,
    /// Downrange distance X, m.
    pub x_m: f64,
    /// Mach number.
    pub mach: f64,
    /// α_t, rad.
    pub alpha_t_rad: f64,
}

/// The peaks and troughs of α_t, each in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Envelope {
    /// Local maxima (the amplitude envelope).
    pub peaks: Vec<Extremum>,
    /// Local minima.
    pub troughs: Vec<Extremum>,
}

/// The extremum near interior sample `i`, refined by a parabola through `i − 1, i, i + 1`.
fn refine(s: &[FlightSample], i: usize) -> Extremum {
    let (a, b, c) = (s[i - 1].alpha_t_rad, s[i].alpha_t_rad, s[i + 1].alpha_t_rad);
    let denom = a - 2.0 * b + c;
    // Vertex offset in samples, within (−½, ½) for a true extremum; 0 on a flat top.
    let d = if denom.abs() > 0.0 {
        (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let value = b - 0.25 * (a - c) * d;
    let (j, f) = if d >= 0.0 { (i, d) } else { (i - 1, 1.0 + d) };
    let lerp = |p: f64, q: f64| p + (q - p) * f;
    Extremum {
        t_s: lerp(s[j].t_s, s[j + 1].t_s),
        x_m: lerp(s[j].position_m[0], s[j + 1].position_m[0]),
        mach: lerp(s[j].mach, s[j + 1].mach),
        alpha_t_rad: value,
    }
}

/// The envelope of α_t over `samples` (time order, fine enough to resolve the oscillation: at least
/// ~10 samples per cycle of α_t).
pub fn envelope(samples: &[FlightSample]) -> Envelope {
    if samples.len() < 3 {
        return Envelope::default();
    }
    // Alternating extrema of the sampled curve (plateaus take their first sample).
    let mut ext: Vec<(usize, bool)> = Vec::new();
    let mut last_dir = 0i8;
    for i in 1..samples.len() {
        let dv = samples[i].alpha_t_rad - samples[i - 1].alpha_t_rad;
        let dir = if dv > 0.0 {
            1
        } else if dv < 0.0 {
            -1
        } else {
            0
        };
        if dir == 0 {
            continue;
        }
        if last_dir != 0 && dir != last_dir {
            ext.push((i - 1, last_dir > 0));
        }
        last_dir = dir;
    }
    // Drop pairs of extrema with less prominence than the threshold (ripple), keeping alternation.
    let mut kept: Vec<(usize, bool)> = Vec::new();
    for e in ext {
        kept.push(e);
        while kept.len() >= 2 {
            let n = kept.len();
            let (i1, _) = kept[n - 2];
            let (i2, _) = kept[n - 1];
            let rise = (samples[i1].alpha_t_rad - samples[i2].alpha_t_rad).abs();
            if rise < MIN_PROMINENCE_RAD {
                kept.truncate(n - 2);
            } else {
                break;
            }
        }
    }
    // An extremum at either end that barely differs from the end sample is the edge of the grid,
    // not a cycle (e.g. a maximum a few samples after the start).
    let value = |i: usize| samples[i].alpha_t_rad;
    let (first, last) = (value(0), value(samples.len() - 1));
    while kept
        .first()
        .is_some_and(|&(i, _)| (value(i) - first).abs() < MIN_PROMINENCE_RAD)
    {
        kept.remove(0);
    }
    while kept
        .last()
        .is_some_and(|&(i, _)| (value(i) - last).abs() < MIN_PROMINENCE_RAD)
    {
        kept.pop();
    }
    let mut out = Envelope::default();
    for (i, is_peak) in kept {
        let e = refine(samples, i);
        if is_peak {
            out.peaks.push(e);
        } else {
            out.troughs.push(e);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, a: f64) -> FlightSample {
        FlightSample {
            t_s: t,
            position_m: [1000.0 * t, 0.0, 0.0],
            euler_rad: (0.0, 0.0, 0.0),
            speed_m_s: 1000.0,
            mach: 3.0 - t,
            alpha_t_rad: a,
            alpha_rad: 0.0,
            beta_rad: 0.0,
            alpha_fp_rad: 0.0,
            beta_fp_rad: 0.0,
        }
    }

    /// A growing rectified oscillation `e^{σt}|sin ωt|` plus an offset: the peaks are found once per
    /// half period with the amplitude of the smooth maxima.
    #[test]
    fn peaks_of_a_growing_oscillation() {
        let (w, sig) = (2.0 * std::f64::consts::PI * 5.0, 0.8);
        let s: Vec<_> = (0..=2000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                // 0.05 + 0.02 e^{σt} cos ωt: smooth, peaks at t = k/5 s.
                sample(t, 0.05 + 0.02 * (sig * t).exp() * (w * t).cos())
            })
            .collect();
        let env = envelope(&s);
        // Peaks at k/5 s for k = 1..9 (t = 0 and 2 are edges), troughs at (k + ½)/5 s.
        assert_eq!(env.peaks.len(), 9);
        assert_eq!(env.troughs.len(), 10);
        let f = |t: f64| 0.05 + 0.02 * (sig * t).exp() * (w * t).cos();
        for (k, p) in env.peaks.iter().enumerate() {
            let t = (k + 1) as f64 / 5.0;
            // The true maximum, by brute force on a 1e-7 s grid around t.
            let best = (-20_000..=20_000)
                .map(|i| f(t + i as f64 * 1e-7))
                .fold(f64::MIN, f64::max);
            // Tolerances: the growth shifts the maximum by ~σ/ω² ≈ 8e-4 s; the parabola through
            // samples 1e-3 s apart is accurate to ~1e-7 rad here.
            assert!((p.t_s - t).abs() < 1e-3, "{} vs {t}", p.t_s);
            assert!(
                (p.alpha_t_rad - best).abs() < 1e-6,
                "{} vs {best}",
                p.alpha_t_rad
            );
            assert!((p.x_m - 1000.0 * p.t_s).abs() < 1e-9);
        }
    }

    #[test]
    fn ripple_is_not_a_cycle() {
        let s: Vec<_> = (0..100)
            .map(|i| sample(i as f64, 0.1 + 1e-7 * (i as f64).sin()))
            .collect();
        assert!(envelope(&s).peaks.is_empty());
    }
}
