//! Shot-to-shot scatter of the true aerodynamics (a spec's `[scatter]`, [`ScatterSpec`]): the
//! random-effects model of repeated firings, `θ_i = θ + η_i`, `η_i ~ N(0, τ²)` — each shot `i`'s
//! true value of a listed term is drawn once about the stated (population) value `θ` of `[aero]`.
//! For the model and the estimation of τ² from a group of shots see DerSimonian & Laird,
//! "Meta-analysis in clinical trials", Controlled Clinical Trials 7 (1986) 177–188.
//!
//! The draw of a term is `value = stated + σ·z`, with `σ = relative·|stated|` or the given `sigma`,
//! and `z` one standard-normal draw (`rand_distr::StandardNormal`) from
//! `ChaCha8Rng::seed_from_u64(seed)` on a stream of the term's own: [`term_stream`], the 64-bit
//! FNV-1a hash of the term's canonical key (`Cmqs.a0`) with the top bit set. `seed` is the
//! table's `seed`, else the spec's. The measurement noise uses streams 0 and 1 of the spec's seed
//! (see [`super::synth`]), which a scatter stream never is; so adding, removing or changing
//! `[scatter]` leaves the noise of a shot unchanged, and each term's draw does not depend on which
//! other terms are listed.

use super::error::SynthError;
use super::spec::{AeroTermsFile, ScatterSpec, ScatterTermSpec, SimulationSpec};
use crate::physics::aero::{exponent_key, parse_exponent_key};
use crate::physics::Coefficient;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Top bit of every scatter stream: the noise streams (0, 1) never have it.
const SCATTER_STREAM_BIT: u64 = 1 << 63;

/// FNV-1a 64-bit offset basis and prime (Fowler, Noll, Vo; IETF draft-eastlake-fnv).
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// See [`FNV_OFFSET`].
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// The ChaCha stream of a term's draw: FNV-1a of its canonical key, top bit set.
pub fn term_stream(canonical_key: &str) -> u64 {
    let hash = canonical_key.bytes().fold(FNV_OFFSET, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(FNV_PRIME)
    });
    hash | SCATTER_STREAM_BIT
}

/// The population a shot's true aerodynamics were drawn from; recorded in its truth file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Population {
    /// The stated terms of the spec's `[aero]` (the population means θ).
    pub aero: AeroTermsFile,
    /// The spec's `[scatter]` table as written.
    pub scatter: ScatterSpec,
    /// The seed the draws used (the table's `seed`, else the spec's).
    pub seed: u64,
    /// One draw per `[scatter]` entry, in the order of the canonical keys.
    pub draws: Vec<ScatterDraw>,
}

/// The draw of one term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatterDraw {
    /// Canonical term key (`Cmqs.a0`).
    pub key: String,
    /// The stated value θ (the population mean).
    pub stated: f64,
    /// The 1σ τ of the scatter, in the term's units.
    pub sigma: f64,
    /// This shot's true value θ + τ·z.
    pub value: f64,
}

/// A `[scatter]` entry resolved against `[aero]`.
struct Resolved {
    /// Canonical key.
    key: String,
    /// Coefficient key in `[aero]`.
    coefficient: &'static str,
    /// Index of the term in the coefficient's list.
    index: usize,
    /// The stated value.
    stated: f64,
    /// The absolute σ.
    sigma: f64,
}

/// The field of an entry in messages: `scatter."Cmqs.a0"`.
fn entry_field(name: &str) -> String {
    format!("scatter.{name:?}")
}

/// Check the entries of `[scatter]` against `[aero]`: a known term key, stated once in `[aero]`,
/// listed once (in any spelling), exactly one of `relative`/`sigma`, finite and ≥ 0.
fn resolve(spec: &SimulationSpec, scatter: &ScatterSpec) -> Result<Vec<Resolved>, SynthError> {
    let mut out: Vec<Resolved> = Vec::with_capacity(scatter.terms.len());
    for (name, entry) in &scatter.terms {
        let field = entry_field(name);
        let (coefficient, alpha_power, mach_power) = parse_term_key(name).ok_or_else(|| {
            spec.err(
                &field,
                format!(
                    "unknown term key {name:?} (expected `seed` or a fit-configuration term key \
                     such as \"Cmqs.a0\" or \"Cm.a1\": coefficient {} then .aK, .mJ or .aKmJ)",
                    Coefficient::ALL.map(Coefficient::key).join(", ")
                ),
            )
        })?;
        let key = format!(
            "{}.{}",
            coefficient.key(),
            exponent_key(alpha_power, mach_power)
        );
        if let Some(other) = out.iter().find(|r| r.key == key) {
            return Err(spec.err(
                &field,
                format!(
                    "term {key} is listed twice in [scatter] (also as {:?})",
                    other.key
                ),
            ));
        }
        let list = spec
            .aero
            .get(coefficient.key())
            .map_or(&[][..], Vec::as_slice);
        let matches: Vec<usize> = list
            .iter()
            .enumerate()
            .filter(|(_, [_, a, m])| *a == f64::from(alpha_power) && *m == f64::from(mach_power))
            .map(|(i, _)| i)
            .collect();
        let index = match matches[..] {
            [i] => i,
            [] => {
                return Err(spec.err(
                    &field,
                    format!(
                    "term {key} is not in [aero]; a scatter is drawn about the term's stated value"
                ),
                ))
            }
            _ => {
                return Err(spec.err(
                    &field,
                    format!(
                    "term {key} is stated {} times in [aero]; state it once to give it a scatter",
                    matches.len()
                ),
                ))
            }
        };
        let stated = list[index][0];
        let sigma = entry_sigma(spec, &field, entry, stated)?;
        out.push(Resolved {
            key,
            coefficient: coefficient.key(),
            index,
            stated,
            sigma,
        });
    }
    out.sort_by(|a, b| a.key.cmp(&b.key));
    Ok(out)
}

/// A term key `Cmqs.a0` → (coefficient, α exponent, Mach exponent): the syntax of the fit
/// configuration's `TermKey::parse`.
fn parse_term_key(name: &str) -> Option<(Coefficient, u32, u32)> {
    let (c, e) = name.trim().split_once('.')?;
    let coefficient = Coefficient::from_key(c)?;
    let (a, m) = parse_exponent_key(e)?;
    Some((coefficient, a, m))
}

/// The absolute σ of an entry: exactly one of `relative` (× |stated|) and `sigma`, finite, ≥ 0.
fn entry_sigma(
    spec: &SimulationSpec,
    field: &str,
    entry: &ScatterTermSpec,
    stated: f64,
) -> Result<f64, SynthError> {
    let (name, v, scale) = match (entry.relative, entry.sigma) {
        (Some(r), None) => ("relative", r, stated.abs()),
        (None, Some(s)) => ("sigma", s, 1.0),
        (Some(_), Some(_)) => {
            return Err(spec.err(
                field,
                "give one of `relative` (a fraction of the stated value) and `sigma` (absolute), not both",
            ))
        }
        (None, None) => {
            return Err(spec.err(
                field,
                "expected `relative` (a fraction of the stated value) or `sigma` (absolute), e.g. { relative = 0.10 }",
            ))
        }
    };
    if !(v.is_finite() && v >= 0.0) {
        return Err(spec.err(
            format!("{field}.{name}"),
            format!("expected a finite number ≥ 0, found {v}"),
        ));
    }
    Ok(v * scale)
}

impl SimulationSpec {
    /// Check `[scatter]` (if any) against `[aero]`; part of [`SimulationSpec::validate`].
    pub(crate) fn validate_scatter(&self) -> Result<(), SynthError> {
        match &self.scatter {
            Some(scatter) => resolve(self, scatter).map(|_| ()),
            None => Ok(()),
        }
    }

    /// The seed of the scatter draws: the table's `seed`, else the spec's.
    pub fn scatter_seed(&self) -> u64 {
        self.scatter
            .as_ref()
            .and_then(|s| s.seed)
            .unwrap_or(self.seed)
    }

    /// This shot's true aerodynamic terms: `[aero]` with each `[scatter]` term drawn (see the
    /// module page), and the population they were drawn from (`None` without `[scatter]`: the
    /// terms are `[aero]`'s).
    pub fn true_aero(&self) -> Result<(AeroTermsFile, Option<Population>), SynthError> {
        let Some(scatter) = &self.scatter else {
            return Ok((self.aero.clone(), None));
        };
        let seed = self.scatter_seed();
        let mut aero = self.aero.clone();
        let mut draws = Vec::new();
        for r in resolve(self, scatter)? {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(term_stream(&r.key));
            let z: f64 = StandardNormal.sample(&mut rng);
            let value = r.stated + r.sigma * z;
            if let Some(term) = aero
                .get_mut(r.coefficient)
                .and_then(|list| list.get_mut(r.index))
            {
                term[0] = value;
            }
            draws.push(ScatterDraw {
                key: r.key,
                stated: r.stated,
                sigma: r.sigma,
                value,
            });
        }
        Ok((
            aero,
            Some(Population {
                aero: self.aero.clone(),
                scatter: scatter.clone(),
                seed,
                draws,
            }),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_never_those_of_the_noise() {
        for key in [
            "CA.a0",
            "Cmqs.a0",
            "Cm.a1",
            "Cm.a3",
            "CN.a1",
            "Clp.a0",
            "Cmqs.a2m1",
        ] {
            let s = term_stream(key);
            assert!(s != 0 && s != 1, "{key}");
        }
        assert_ne!(term_stream("CA.a0"), term_stream("Cmqs.a0"));
        // FNV-1a of the empty string is the offset basis.
        assert_eq!(term_stream(""), FNV_OFFSET | SCATTER_STREAM_BIT);
    }
}
