//! Attitude: unit quaternions (body-to-range, scalar first) and Z-Y-X Euler angles (conventions.md §1).
//!
//! `q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)`; the direction cosine matrix `C_RB = R_z(ψ) R_y(θ) R_x(φ)` maps body
//! vectors to the range frame. Formulas: Stevens, Lewis & Johnson, *Aircraft Control and Simulation*,
//! 3rd ed. (2016), §1.8 (eqs. 1.8-15, 1.8-18).

use super::scalar::{c, Scalar};

/// Z-Y-X Euler angles, rad.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EulerAngles {
    /// Roll φ about body x, rad.
    pub roll_rad: f64,
    /// Pitch θ about the intermediate y, rad (nose up positive).
    pub pitch_rad: f64,
    /// Yaw ψ about range Z, rad (nose right positive).
    pub yaw_rad: f64,
}

/// Quaternion `(w, x, y, z)` from Z-Y-X Euler angles (φ, θ, ψ).
pub fn quat_from_euler<T: Scalar>(roll: T, pitch: T, yaw: T) -> [T; 4] {
    let (sr, cr) = (roll * 0.5).sin_cos();
    let (sp, cp) = (pitch * 0.5).sin_cos();
    let (sy, cy) = (yaw * 0.5).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// Normalise a quaternion.
#[inline]
pub fn normalize<T: Scalar>(q: [T; 4]) -> [T; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// Body-to-range direction cosine matrix `C_RB` of a unit quaternion (row-major).
#[inline]
pub fn dcm<T: Scalar>(q: &[T; 4]) -> [[T; 3]; 3] {
    let [w, x, y, z] = *q;
    let one: T = c(1.0);
    [
        [
            one - (y * y + z * z) * 2.0,
            (x * y - w * z) * 2.0,
            (x * z + w * y) * 2.0,
        ],
        [
            (x * y + w * z) * 2.0,
            one - (x * x + z * z) * 2.0,
            (y * z - w * x) * 2.0,
        ],
        [
            (x * z - w * y) * 2.0,
            (y * z + w * x) * 2.0,
            one - (x * x + y * y) * 2.0,
        ],
    ]
}

/// Z-Y-X Euler angles `(roll, pitch, yaw)` of a quaternion (normalised first).
///
/// At θ = ±90° (gimbal lock) roll and yaw are not separable; the sine is clamped to keep asin real.
pub fn euler_from_quat<T: Scalar>(q: &[T; 4]) -> (T, T, T) {
    let [w, x, y, z] = normalize(*q);
    let one: T = c(1.0);
    let roll = ((w * x + y * z) * 2.0).atan2(one - (x * x + y * y) * 2.0);
    let mut s = (w * y - z * x) * 2.0;
    if s.re() > 1.0 {
        s = one;
    } else if s.re() < -1.0 {
        s = -one;
    }
    let pitch = s.asin();
    let yaw = ((w * z + x * y) * 2.0).atan2(one - (y * y + z * z) * 2.0);
    (roll, pitch, yaw)
}

/// Matrix–vector product `C v`.
#[inline]
pub fn mat_vec<T: Scalar>(m: &[[T; 3]; 3], v: &[T; 3]) -> [T; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Transposed matrix–vector product `Cᵀ v`.
#[inline]
pub fn mat_t_vec<T: Scalar>(m: &[[T; 3]; 3], v: &[T; 3]) -> [T; 3] {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// A measured Z-Y-X attitude brought to the principal branch `|θ| ≤ π/2`, in which
/// [`euler_from_quat`] gives the model's: `(φ, θ, ψ)` and `(φ + π, π − θ, ψ + π)` are the same
/// rotation (conventions.md §1), and with roll unmeasured `(θ, ψ)` and `(π − θ, ψ + π)` the same
/// nose direction. Angles are `[roll, pitch, yaw]` in rad, `None` where not measured; the
/// second value says whether the triple was written in the other branch (`|θ| > π/2`). Without a
/// pitch there is no branch to choose. A yaw or roll outside `[−π, π]` is wrapped into `(−π, π]`;
/// values inside are kept bit for bit, so data already in the principal branch is unchanged.
pub fn principal_attitude(angles: [Option<f64>; 3]) -> ([Option<f64>; 3], bool) {
    use std::f64::consts::PI;
    let keep_or_wrap = |a: f64| if a.abs() <= PI { a } else { wrap_pi(a) };
    let [roll, pitch, yaw] = angles;
    match pitch {
        Some(theta) if keep_or_wrap(theta).abs() > PI / 2.0 => {
            let theta = keep_or_wrap(theta);
            let turned = |a: Option<f64>| a.map(|a| wrap_pi(a + PI));
            ([turned(roll), Some(wrap_pi(PI - theta)), turned(yaw)], true)
        }
        _ => (
            [
                roll.map(keep_or_wrap),
                pitch.map(keep_or_wrap),
                yaw.map(keep_or_wrap),
            ],
            false,
        ),
    }
}

/// Wrap an angle into `(−π, π]`.
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// quaternion ↔ Euler round trip away from gimbal lock.
        #[test]
        fn euler_quat_round_trip(roll in -3.1f64..3.1, pitch in -1.5f64..1.5, yaw in -3.1f64..3.1) {
            let q = quat_from_euler(roll, pitch, yaw);
            let (r2, p2, y2) = euler_from_quat(&q);
            // Round trip through sin/cos/atan2: a few ulps of π; 1e-12 rad leaves margin.
            prop_assert!((wrap_pi(r2 - roll)).abs() < 1e-12);
            prop_assert!((p2 - pitch).abs() < 1e-12);
            prop_assert!((wrap_pi(y2 - yaw)).abs() < 1e-12);
        }

        /// The DCM of the quaternion equals R_z(ψ) R_y(θ) R_x(φ).
        #[test]
        fn dcm_matches_rotation_product(roll in -3.1f64..3.1, pitch in -1.5f64..1.5, yaw in -3.1f64..3.1) {
            let m = dcm(&quat_from_euler(roll, pitch, yaw));
            let (sr, cr) = roll.sin_cos(); let (sp, cp) = pitch.sin_cos(); let (sy, cy) = yaw.sin_cos();
            let rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]];
            let ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]];
            let rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]];
            let mul = |a: [[f64;3];3], b: [[f64;3];3]| {
                let mut o = [[0.0;3];3];
                for i in 0..3 { for j in 0..3 { for k in 0..3 { o[i][j] += a[i][k]*b[k][j]; } } }
                o
            };
            let r = mul(mul(rz, ry), rx);
            for i in 0..3 { for j in 0..3 { prop_assert!((r[i][j] - m[i][j]).abs() < 1e-14); } }
        }
    }

    proptest! {
        /// The other Z-Y-X branch of an attitude gives the same rotation, and
        /// [`principal_attitude`] brings it back to the principal triple.
        #[test]
        fn branches_are_one_rotation(roll in -3.1f64..3.1, pitch in -1.5f64..1.5, yaw in -3.1f64..3.1) {
            use std::f64::consts::PI;
            let alt = [roll + PI, PI - pitch, yaw + PI];
            let (q1, q2) = (quat_from_euler(roll, pitch, yaw), quat_from_euler(alt[0], alt[1], alt[2]));
            let (m1, m2) = (dcm(&q1), dcm(&q2));
            for i in 0..3 { for j in 0..3 { prop_assert!((m1[i][j] - m2[i][j]).abs() < 1e-14); } }
            let ([r, p, y], flipped) = principal_attitude([Some(alt[0]), Some(wrap_pi(alt[1])), Some(alt[2])]);
            prop_assert!(flipped);
            // A sum with π and its removal: a few ulps of π.
            prop_assert!(wrap_pi(r.unwrap() - roll).abs() < 1e-12);
            prop_assert!((p.unwrap() - pitch).abs() < 1e-12);
            prop_assert!(wrap_pi(y.unwrap() - yaw).abs() < 1e-12);
        }
    }

    #[test]
    fn principal_data_is_kept_bit_for_bit() {
        let a = [Some(-3.0), Some(1.2), Some(std::f64::consts::PI)];
        assert_eq!(principal_attitude(a), (a, false));
        let ([_, _, y], _) = principal_attitude([None, Some(0.1), Some(3.2)]);
        assert!((y.unwrap() - (3.2 - 2.0 * std::f64::consts::PI)).abs() < 1e-15);
    }

    #[test]
    fn nose_up_is_negative_z() {
        // θ > 0 raises the nose: the body x axis points to −Z (up) in the range frame.
        let m = dcm(&quat_from_euler(0.0, 0.1, 0.0));
        assert!(m[2][0] < 0.0);
        // ψ > 0 turns the nose right (+Y).
        let m = dcm(&quat_from_euler(0.0, 0.0, 0.1));
        assert!(m[1][0] > 0.0);
    }
}
