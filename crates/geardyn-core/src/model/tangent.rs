//! Forms that carry the tangent (variational) flow along with the state.
//!
//! Within a contact mode the vector field is affine in the state, dy/dτ = A(τ) y + b(τ), so the
//! variational equations Φ' = A(τ) Φ need no differentiation: A v = f(τ, v) − f(τ, 0) with the
//! force linearised as f_lin(v) = κ(τ) δ_v + c δ'_v in contact and c δ'_v separated (c the
//! damping acting in the mode: 2ζ_m, or 0 separated with the damping in contact only; friction
//! arms and κ from τ). The state of `Tangent<F>` is [y (N), Φ column-major (N×N)], M = N + N²;
//! `Tangent1<F>` carries a single tangent vector, [y, v], M = 2N: what the largest Lyapunov
//! exponent needs, at a fraction of the cost (Benettin's first column evolves on its own).
//!
//! **Time events** (stiffness jump, pair enters/leaves, friction reversal) lie on surfaces
//! τ = τ_k independent of the state: their saltation matrix is the identity, Φ is continuous.
//!
//! **State events** on h(τ, y) = δ ∓ b = 0, with ∇_y h = ∇δ (the DELTA weights) and
//! dh/dτ|⁻ = δ' along the old flow: S = I + (f⁺ − f⁻) ∇δᵀ / δ', Φ⁺ = S Φ⁻. The driver evaluates
//! f⁻ and f⁺ in the two modes, so S holds whatever jumps (κ g = 0 on the surface): with the
//! damping in contact only, the damping force 2ζ_m δ' and its friction; with the damping in every
//! mode, only the friction of 2ζ_m δ' (friction acts in contact only; S = I when μ = 0). As δ' → 0
//! (grazing) S blows up: the orbit's stability changes non-smoothly there (docs/floquet.md).

use super::{Bearing3, Bearing4, Contact, Form, Params, Torsional};

/// The form F with its tangent flow; see the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tangent<F>(F);

/// The form F with one tangent vector; see the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tangent1<F>(F);

const fn padded<const N: usize, const M: usize>(a: [f64; N]) -> [f64; M] {
    let mut out = [0.0; M];
    let mut i = 0;
    while i < N {
        out[i] = a[i];
        i += 1;
    }
    out
}

/// Linearised contact for a tangent vector v: same mode, κ, damping, arms; force from v alone
/// (κ = 0 separated, so there only the damping force, if any, remains).
#[inline]
fn linear_contact<const N: usize, F: Form<N>>(c: &Contact, v: &[f64; N]) -> Contact {
    if c.sigma == 0.0 && c.damping == 0.0 {
        return Contact { force: 0.0, ..*c };
    }
    let (mut d, mut dd) = (0.0, 0.0);
    for i in 0..N {
        d += F::DELTA[i] * v[i];
        dd += F::DDELTA[i] * v[i];
    }
    Contact { force: c.kappa * d + c.damping * dd, ..*c }
}

/// `$wrapper<$f>` as a form of $m = $n (1 + $k) states: the state and $k tangent vectors.
macro_rules! tangent_form {
    ($wrapper:ident, $f:ty, $n:expr, $k:expr, $m:expr, $name:expr) => {
        impl Form<$m> for $wrapper<$f> {
            const DELTA: [f64; $m] = padded::<$n, $m>(<$f as Form<$n>>::DELTA);
            const DDELTA: [f64; $m] = padded::<$n, $m>(<$f as Form<$n>>::DDELTA);
            const NAME: &'static str = $name;

            #[inline]
            fn accelerations(p: &Params, y: &[f64; $m], c: &Contact, dy: &mut [f64; $m]) {
                let mut x = [0.0; $n];
                let mut dx = [0.0; $n];
                x.copy_from_slice(&y[..$n]);
                <$f as Form<$n>>::accelerations(p, &x, c, &mut dx);
                dy[..$n].copy_from_slice(&dx);
                // the constant part b(τ) = f(τ, 0) with zero force: subtracted from each column
                let zero = [0.0; $n];
                let mut b = [0.0; $n];
                <$f as Form<$n>>::accelerations(p, &zero, &Contact { force: 0.0, ..*c }, &mut b);
                for j in 0..$k {
                    let mut v = [0.0; $n];
                    v.copy_from_slice(&y[$n + j * $n..$n + (j + 1) * $n]);
                    let cl = linear_contact::<$n, $f>(c, &v);
                    <$f as Form<$n>>::accelerations(p, &v, &cl, &mut dx);
                    for i in 0..$n {
                        dy[$n + j * $n + i] = dx[i] - b[i];
                    }
                }
            }

            fn energy(p: &Params, y: &[f64; $m]) -> f64 {
                let mut x = [0.0; $n];
                x.copy_from_slice(&y[..$n]);
                <$f as Form<$n>>::energy(p, &x)
            }

            fn external_powers(p: &Params, y: &[f64; $m], c: &Contact) -> (f64, f64, f64) {
                let mut x = [0.0; $n];
                x.copy_from_slice(&y[..$n]);
                <$f as Form<$n>>::external_powers(p, &x, c)
            }

            // the state's sizes are its form's; the tangent vectors, renormalised every period,
            // do not drift
            #[inline(always)]
            fn magnitudes(y: &[f64; $m]) -> [f64; $m] {
                let mut x = [0.0; $n];
                x.copy_from_slice(&y[..$n]);
                let mut m = y.map(f64::abs);
                m[..$n].copy_from_slice(&<$f as Form<$n>>::magnitudes(&x));
                m
            }

            fn apply_saltation(y: &mut [f64; $m], f_minus: &[f64; $m], f_plus: &[f64; $m], ddelta: f64) {
                // Φ⁺ = (I + (f⁺ − f⁻) ∇δᵀ / δ') Φ⁻, column by column
                for j in 0..$k {
                    let col = $n + j * $n;
                    let mut grad = 0.0;
                    for i in 0..$n {
                        grad += <$f as Form<$n>>::DELTA[i] * y[col + i];
                    }
                    let scale = grad / ddelta;
                    for i in 0..$n {
                        y[col + i] += (f_plus[i] - f_minus[i]) * scale;
                    }
                }
            }
        }
    };
}

tangent_form!(Tangent, Torsional, 2, 2, 6, "torsional+tangent");
tangent_form!(Tangent, Bearing3, 6, 6, 42, "bearing3+tangent");
tangent_form!(Tangent, Bearing4, 8, 8, 72, "bearing4+tangent");
tangent_form!(Tangent1, Torsional, 2, 1, 4, "torsional+vector");
tangent_form!(Tangent1, Bearing3, 6, 1, 12, "bearing3+vector");
tangent_form!(Tangent1, Bearing4, 8, 1, 16, "bearing4+vector");

/// [y, I]: the initial state of a tangent run from y.
pub fn with_identity<const N: usize, const M: usize>(y: &[f64; N]) -> [f64; M] {
    let mut z = [0.0; M];
    z[..N].copy_from_slice(y);
    for j in 0..N {
        z[N + j * N + j] = 1.0;
    }
    z
}
