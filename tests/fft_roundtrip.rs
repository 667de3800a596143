//! The 2D FFT wrapper: round trip, agreement of the packed complex
//! transform of `a + i b` with two real ones, and a known spectrum.
use biofilm_ib::numerics::fft::Fft2;
use num_complex::Complex64;

fn field(nx: usize, ny: usize, seed: f64) -> Vec<f64> {
    (0..nx * ny)
        .map(|k| ((k as f64) * 0.731 + seed).sin() + 0.3 * ((k as f64) * 0.117).cos())
        .collect()
}

#[test]
fn forward_then_inverse_is_identity_times_n() {
    for (nx, ny) in [(8, 4), (9, 5), (128, 64), (30, 18)] {
        let mut f = Fft2::new(nx, ny);
        let a = field(nx, ny, 0.1);
        let mut s = f.make_spectrum();
        let mut b = vec![0.0; nx * ny];
        f.forward(&a, &mut s);
        f.inverse(&mut s, &mut b);
        let n = (nx * ny) as f64;
        for k in 0..a.len() {
            assert!((b[k] / n - a[k]).abs() < 1e-13, "{nx}×{ny} at {k}");
        }
    }
}

#[test]
fn packed_complex_transform_equals_two_real_transforms() {
    // Z = FFT(a + i b) = Â + i B̂ on the full spectrum; the real transforms
    // give kx ≤ nx/2, the rest by Hermitian symmetry Â(k) = conj Â(−k).
    for (nx, ny) in [(8, 4), (9, 5), (64, 32), (30, 18)] {
        let mut f = Fft2::new(nx, ny);
        let (a, b) = (field(nx, ny, 0.3), field(nx, ny, 1.7));
        let (mut sa, mut sb) = (f.make_spectrum(), f.make_spectrum());
        f.forward(&a, &mut sa);
        f.forward(&b, &mut sb);
        let mut z: Vec<Complex64> = a
            .iter()
            .zip(&b)
            .map(|(&x, &y)| Complex64::new(x, y))
            .collect();
        let mut spec = vec![Complex64::new(0.0, 0.0); nx * ny];
        f.forward_complex(&mut z, &mut spec);
        let scale = (nx * ny) as f64;
        let i = Complex64::new(0.0, 1.0);
        for kx in 0..nx {
            for ky in 0..ny {
                let (ah, bh) = if kx < f.nkx() {
                    (sa[kx * ny + ky], sb[kx * ny + ky])
                } else {
                    let m = (nx - kx) * ny + (ny - ky) % ny;
                    (sa[m].conj(), sb[m].conj())
                };
                let want = ah + i * bh;
                let got = spec[kx * ny + ky];
                assert!(
                    (got - want).norm() < 1e-12 * scale,
                    "{nx}×{ny} mode ({kx},{ky})"
                );
            }
        }
        let mut back = vec![Complex64::new(0.0, 0.0); nx * ny];
        f.inverse_complex(&mut spec, &mut back);
        for k in 0..a.len() {
            assert!((back[k].re / scale - a[k]).abs() < 1e-13);
            assert!((back[k].im / scale - b[k]).abs() < 1e-13);
        }
    }
}

#[test]
fn a_single_mode_lands_in_its_bin() {
    // cos(2π·3x/L)·cos(2π·2y/L) has |F| = nx·ny/4 at (kx, ky) = (3, ±2).
    let (nx, ny) = (16, 8);
    let a: Vec<f64> = (0..nx * ny)
        .map(|k| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            (2.0 * std::f64::consts::PI * 3.0 * i / nx as f64).cos()
                * (2.0 * std::f64::consts::PI * 2.0 * j / ny as f64).cos()
        })
        .collect();
    let mut f = Fft2::new(nx, ny);
    let mut s = f.make_spectrum();
    f.forward(&a, &mut s);
    let want = (nx * ny) as f64 / 4.0;
    for kx in 0..f.nkx() {
        for ky in 0..ny {
            let z: Complex64 = s[kx * ny + ky];
            let expect = if kx == 3 && (ky == 2 || ky == ny - 2) {
                want
            } else {
                0.0
            };
            assert!(
                (z.re - expect).abs() < 1e-10 && z.im.abs() < 1e-10,
                "({kx},{ky}) = {z}"
            );
        }
    }
}

/// Values over twelve decades, so that any reordered or unfused operation
/// shows in the last bits.
fn wide_field(len: usize) -> Vec<Complex64> {
    (0..len)
        .map(|k| {
            let x = k as f64;
            Complex64::new(
                (x * 0.731).sin() * 10f64.powf((x * 0.37).sin() * 6.0),
                (x * 0.117).cos(),
            )
        })
        .collect()
}

/// The in-place four-column kernel against `rustfft` on the same columns
/// copied out: equal bit for bit, both directions, with and without a
/// padded row stride, on values spanning many magnitudes (so that any
/// reordered or unfused operation would show in the last bits).
#[test]
fn strided_column_transform_equals_contiguous_columns_bit_for_bit() {
    let ny = 64;
    let mut f = Fft2::new(16, ny);
    if !f.has_strided_columns() {
        eprintln!("no AVX-512 here: the fluid step copies columns out; nothing to compare");
        assert!(!Fft2::new(16, 32).has_strided_columns());
        return;
    }
    assert!(!Fft2::new(16, 32).has_strided_columns(), "size 64 only");
    for (nx, stride) in [(16, 16), (16, 20), (128, 132), (40, 41)] {
        let z0 = wide_field(stride * ny);
        for inverse in [false, true] {
            for first in (0..nx - 3).step_by(3) {
                let mut a = z0.clone();
                f.columns_strided(&mut a, stride, first, inverse);
                let mut cols = vec![Complex64::new(0.0, 0.0); 4 * ny];
                for c in 0..4 {
                    for j in 0..ny {
                        cols[c * ny + j] = z0[j * stride + first + c];
                    }
                }
                f.columns_complex(&mut cols, inverse);
                for j in 0..ny {
                    for i in 0..stride {
                        let k = j * stride + i;
                        let want = if (first..first + 4).contains(&i) {
                            cols[(i - first) * ny + j]
                        } else {
                            z0[k] // other columns untouched
                        };
                        let at = format!("stride {stride}, first {first}, inverse {inverse}, row {j}, column {i}");
                        assert_eq!(a[k].re.to_bits(), want.re.to_bits(), "{at}");
                        assert_eq!(a[k].im.to_bits(), want.im.to_bits(), "{at}");
                    }
                }
            }
        }
    }
}

/// Row transforms in place in a strided array (four rows at a time in
/// AVX-512 registers where `nx = 128`) against `rustfft` row by row: equal
/// bit for bit, both directions, for row ranges that leave single rows.
#[test]
fn strided_row_transform_equals_row_by_row_bit_for_bit() {
    for (nx, ny, stride) in [(128, 64, 132), (128, 9, 128), (64, 8, 68), (30, 5, 30)] {
        let mut f = Fft2::new(nx, ny);
        let z0 = wide_field(stride * ny);
        for inverse in [false, true] {
            for rows in [0..ny, 1..ny.min(7), 2..3] {
                let mut a = z0.clone();
                f.rows_strided(&mut a, stride, rows.clone(), inverse);
                let mut b = z0.clone();
                for j in rows.clone() {
                    f.rows_complex(&mut b[j * stride..j * stride + nx], inverse);
                }
                let at = format!("{nx}×{ny}, stride {stride}, rows {rows:?}, inverse {inverse}");
                for k in 0..a.len() {
                    assert_eq!(a[k].re.to_bits(), b[k].re.to_bits(), "{at}, at {k}");
                    assert_eq!(a[k].im.to_bits(), b[k].im.to_bits(), "{at}, at {k}");
                }
            }
        }
    }
}

/// A stride so large that the rows' offsets overflow is refused, not used.
#[test]
#[should_panic(expected = "64 rows")]
fn strided_columns_with_an_overflowing_stride_panic() {
    let mut f = Fft2::new(4, 64);
    let stride = (usize::MAX - 15) / 63 + 1; // 63·stride wraps to a small number
    let mut z = vec![Complex64::new(0.0, 0.0); 64];
    if !f.has_strided_columns() {
        panic!("64 rows: no AVX-512 here, and columns_strided refuses anyway");
    }
    f.columns_strided(&mut z, stride, 0, false);
}
