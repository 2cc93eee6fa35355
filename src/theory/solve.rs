//! Bracketed one-dimensional solvers used by the theory: Brent's minimiser
//! (golden section with parabolic steps) and Brent's root finder (bisection
//! with secant and inverse quadratic steps). Both keep a bracket at every
//! step, so they cannot leave the interval they are given and always stop.
//!
//! References: R. P. Brent, *Algorithms for Minimization without
//! Derivatives* (1973), chapters 4 and 5; the code follows his ALGOL
//! procedures `localmin` and `zero`.

/// Result of [`minimise`]: the abscissa and value of the minimum found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    /// Location x of the minimum (same unit as the bracket).
    pub x: f64,
    /// f(x).
    pub value: f64,
    /// Function evaluations used.
    pub evaluations: usize,
}

/// Brent's `localmin`: a local minimum of `f` on [a, b] to within
/// `2 tol_rel |x| + tol_abs` in x (Brent's tolerance, at least the square
/// root of the machine epsilon times |x| is meaningful; near a smooth minimum
/// f is flat to second order, so x cannot be located better from f alone).
/// At most 500 evaluations.
pub fn minimise(
    mut f: impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    tol_rel: f64,
    tol_abs: f64,
) -> Minimum {
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let (mut a, mut b) = if a < b { (a, b) } else { (b, a) };
    let mut x = a + golden * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let mut evaluations = 1;
    let (mut d, mut e) = (0.0f64, 0.0f64);
    while evaluations < 500 {
        let m = 0.5 * (a + b);
        let tol = tol_rel * x.abs() + tol_abs;
        let t2 = 2.0 * tol;
        if (x - m).abs() <= t2 - 0.5 * (b - a) {
            break;
        }
        let mut golden_step = true;
        if e.abs() > tol {
            // Fit a parabola through x, w, v.
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let r = e;
            e = d;
            if p.abs() < (0.5 * q * r).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < t2 || b - u < t2 {
                    d = if x < m { tol } else { -tol };
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x < m { b - x } else { a - x };
            d = golden * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else if d > 0.0 {
            x + tol
        } else {
            x - tol
        };
        let fu = f(u);
        evaluations += 1;
        if fu <= fx {
            if u < x {
                b = x;
            } else {
                a = x;
            }
            v = w;
            fv = fw;
            w = x;
            fw = fx;
            x = u;
            fx = fu;
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                v = w;
                fv = fw;
                w = u;
                fw = fu;
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    Minimum {
        x,
        value: fx,
        evaluations,
    }
}

/// Brent's `zero`: a root of `f` in [a, b], where f(a) and f(b) must have
/// opposite signs (or one of them be zero), to within `4 ε |x| + 2 tol_abs`
/// (ε the machine epsilon). Returns `None` when the end values do not
/// bracket a root or are not finite. At most 300 evaluations.
pub fn root(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tol_abs: f64) -> Option<f64> {
    let (mut a, mut b) = (a, b);
    let (mut fa, mut fb) = (f(a), f(b));
    if !(fa.is_finite() && fb.is_finite()) || fa * fb > 0.0 {
        return None;
    }
    if fa == 0.0 {
        return Some(a);
    }
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..300 {
        if fb * fc > 0.0 {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + tol_abs;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Some(b);
        }
        if e.abs() < tol || fa.abs() <= fb.abs() {
            d = m;
            e = m;
        } else {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < 3.0 * m * q - (tol * q).abs() && p < (0.5 * e * q).abs() {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol {
            d
        } else if m > 0.0 {
            tol
        } else {
            -tol
        };
        fb = f(b);
        if !fb.is_finite() {
            return None;
        }
    }
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_of_a_quartic() {
        // (x − 0.3)² (1 + x²) has its minimum at 0.3 on [−1, 2].
        let m = minimise(
            |x| (x - 0.3) * (x - 0.3) * (1.0 + x * x),
            -1.0,
            2.0,
            1e-10,
            1e-12,
        );
        assert!((m.x - 0.3).abs() < 1e-8, "{m:?}");
        assert!(m.evaluations < 100);
    }

    #[test]
    fn root_of_a_cubic_and_bad_brackets() {
        let r = root(|x| x * x * x - 2.0, 0.0, 3.0, 0.0).unwrap();
        assert!((r - 2f64.cbrt()).abs() < 1e-15);
        assert_eq!(root(|x| x * x + 1.0, -1.0, 1.0, 0.0), None);
        assert_eq!(root(|_| f64::NAN, -1.0, 1.0, 0.0), None);
    }
}
