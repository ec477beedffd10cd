//! Small dense complex linear algebra (row-major), enough for the lower
//! layer: Hermitian Cholesky, inverse, and a PSD test.

use num_complex::Complex64 as C;

/// In-place Cholesky `A = L L^H` of a Hermitian matrix (lower triangle used,
/// row-major `n x n`). Returns false if `A` is not positive definite.
pub fn cholesky(a: &mut [C], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j].re;
        for k in 0..j {
            d -= a[j * n + k].norm_sqr();
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = C::new(d, 0.0);
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k].conj();
            }
            a[i * n + j] = s / d;
        }
        for i in 0..j {
            a[i * n + j] = C::new(0.0, 0.0);
        }
    }
    true
}

/// The inverse of `A = L L^H` from its Cholesky factor `l`.
pub fn cholesky_inverse(l: &[C], n: usize, out: &mut [C], tmp: &mut [C]) {
    // tmp = L^{-1} (lower triangular), by forward substitution on identity.
    for c in 0..n {
        for i in 0..n {
            let mut s = if i == c { C::new(1.0, 0.0) } else { C::new(0.0, 0.0) };
            for k in 0..i {
                s -= l[i * n + k] * tmp[k * n + c];
            }
            tmp[i * n + c] = s / l[i * n + i].re;
        }
    }
    // A^{-1} = L^{-H} L^{-1}
    for i in 0..n {
        for j in 0..n {
            let mut s = C::new(0.0, 0.0);
            for k in i.max(j)..n {
                s += tmp[k * n + i].conj() * tmp[k * n + j];
            }
            out[i * n + j] = s;
        }
    }
}

/// Real symmetric positive-definite solve by Cholesky (row-major), in place:
/// `a` is destroyed, `b` becomes the solution. False if not PD.
pub fn solve_spd(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    true
}

/// Whether the Hermitian `r` (n x n) is PSD up to `tol * trace`.
pub fn is_psd(r: &[C], n: usize, tol: f64) -> bool {
    let tr: f64 = (0..n).map(|i| r[i * n + i].re).sum::<f64>().abs().max(f64::MIN_POSITIVE);
    let mut a: Vec<C> = r.to_vec();
    for i in 0..n {
        a[i * n + i] += C::new(tol * tr, 0.0);
    }
    cholesky(&mut a, n)
}

/// Largest eigenvalue of a Hermitian PSD matrix by power iteration.
pub fn lambda_max(r: &[C], n: usize) -> f64 {
    let mut v: Vec<C> = (0..n).map(|i| C::new(1.0 + i as f64 * 1e-3, 0.5 - i as f64 * 1e-3)).collect();
    let mut w = vec![C::new(0.0, 0.0); n];
    let mut lam = 0.0;
    for _ in 0..500 {
        for i in 0..n {
            w[i] = (0..n).map(|j| r[i * n + j] * v[j]).sum();
        }
        let norm = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        let new = norm / v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        for i in 0..n {
            v[i] = w[i] / norm;
        }
        if (new - lam).abs() <= 1e-13 * new {
            return new;
        }
        lam = new;
    }
    lam
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_inverse_roundtrip() {
        let n = 3;
        let a0 = vec![
            C::new(4.0, 0.0),
            C::new(1.0, 1.0),
            C::new(0.0, -0.5),
            C::new(1.0, -1.0),
            C::new(3.0, 0.0),
            C::new(0.2, 0.0),
            C::new(0.0, 0.5),
            C::new(0.2, 0.0),
            C::new(2.0, 0.0),
        ];
        let mut l = a0.clone();
        assert!(cholesky(&mut l, n));
        let mut inv = vec![C::new(0.0, 0.0); 9];
        let mut tmp = vec![C::new(0.0, 0.0); 9];
        cholesky_inverse(&l, n, &mut inv, &mut tmp);
        for i in 0..n {
            for j in 0..n {
                let s: C = (0..n).map(|k| a0[i * n + k] * inv[k * n + j]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((s - C::new(want, 0.0)).norm() < 1e-12);
            }
        }
        assert!(is_psd(&a0, n, 0.0));
        assert!((lambda_max(&a0, n) - 5.2).abs() < 1.0);
    }

    #[test]
    fn spd_solve() {
        let mut a = vec![4.0, 1.0, 1.0, 3.0];
        let mut b = vec![1.0, 2.0];
        assert!(solve_spd(&mut a, &mut b, 2));
        assert!((4.0 * b[0] + b[1] - 1.0).abs() < 1e-12 && (b[0] + 3.0 * b[1] - 2.0).abs() < 1e-12);
    }
}
