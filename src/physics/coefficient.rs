//! The seven aerodynamic coefficients of the model (conventions.md §3).

use serde::{Deserialize, Serialize};
use std::fmt;

/// One of the seven aerodynamic coefficients of the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Coefficient {
    /// Axial force `C_A` (positive rearward: drag-like).
    CA,
    /// Normal force `C_N` along −e_c.
    CN,
    /// Pitching moment `C_m` (stable: < 0 for α_t > 0).
    Cm,
    /// Pitch-damping sum `C_mq + C_mα̇` (damping: < 0).
    Cmqs,
    /// Roll damping `C_lp` (damping: < 0).
    Clp,
    /// Roll-driving moment `C_l0` (fin cant).
    Cl0,
    /// Magnus moment `C_np`.
    Cnp,
}

impl Coefficient {
    /// All coefficients, in model order.
    pub const ALL: [Coefficient; 7] = [
        Coefficient::CA,
        Coefficient::CN,
        Coefficient::Cm,
        Coefficient::Cmqs,
        Coefficient::Clp,
        Coefficient::Cl0,
        Coefficient::Cnp,
    ];

    /// The key used in files (`CA`, `CN`, `Cm`, `Cmqs`, `Clp`, `Cl0`, `Cnp`).
    pub fn key(self) -> &'static str {
        match self {
            Coefficient::CA => "CA",
            Coefficient::CN => "CN",
            Coefficient::Cm => "Cm",
            Coefficient::Cmqs => "Cmqs",
            Coefficient::Clp => "Clp",
            Coefficient::Cl0 => "Cl0",
            Coefficient::Cnp => "Cnp",
        }
    }

    /// Parse a file key.
    pub fn from_key(s: &str) -> Option<Coefficient> {
        Coefficient::ALL.into_iter().find(|c| c.key() == s)
    }

    /// Whether the coefficient acts along the cross-flow direction e_c (`CN`, `Cm`, `Cnp`), and so
    /// is odd in α_t; the others are scalars, even in α_t (conventions.md §4).
    pub fn is_directional(self) -> bool {
        matches!(self, Coefficient::CN | Coefficient::Cm | Coefficient::Cnp)
    }

    /// Index 0..7 in [`Coefficient::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Coefficient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}
