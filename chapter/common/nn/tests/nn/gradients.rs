//! Analytic gradients against central finite differences of an independent
//! f64 implementation of the same network and loss.
//!
//! Why the tolerance is meaningful: the reference is plain f64 loops, so its
//! central difference with h = 1e-6 has truncation error O(h²) ≈ 1e-12 and
//! rounding error ≈ 1e-16 / h = 1e-10, both far below f32 resolution. The
//! remaining difference is the f32 rounding of the analytic gradient: each
//! entry sums at most a few hundred products with relative error ≈ 2⁻²⁴, so
//! it is good to ~1e-6 of the size of the gradients. A tolerance of 1e-4
//! relative plus 1e-5 of the tensor's largest gradient leaves a wide margin
//! (the worst entry used about 1 % of it when this was written), and still
//! fails a gradient that is off by 0.1 %, let alone a wrong factor, a missing
//! term or a transposed product. The finite difference is only valid away from ReLU kinks, so each test first checks that no
//! hidden pre-activation lies within 1e-4 of zero.

use nn::{mse_grad, Mlp};

use crate::uniform;

/// Loss of the network in f64, and the smallest |pre-activation| of any
/// hidden unit (to know the finite difference stays off the ReLU kinks).
fn reference(sizes: &[usize], params: &[Vec<f64>], x: &[f64], y: &[f64], n: usize) -> (f64, f64) {
    let layers = sizes.len() - 1;
    let mut closest_kink = f64::INFINITY;
    let mut loss = 0.0;
    for r in 0..n {
        let mut a: Vec<f64> = x[r * sizes[0]..(r + 1) * sizes[0]].to_vec();
        for i in 0..layers {
            let (w, b) = (&params[2 * i], &params[2 * i + 1]);
            let (fan_in, fan_out) = (sizes[i], sizes[i + 1]);
            let mut z = vec![0.0; fan_out];
            for (o, zo) in z.iter_mut().enumerate() {
                let mut s = b[o];
                for (j, aj) in a.iter().enumerate() {
                    s += w[o * fan_in + j] * aj;
                }
                *zo = s;
            }
            if i + 1 < layers {
                for zo in &mut z {
                    closest_kink = closest_kink.min(zo.abs());
                    *zo = zo.max(0.0);
                }
            }
            a = z;
        }
        for (o, ao) in a.iter().enumerate() {
            let e = ao - y[r * sizes[layers] + o];
            loss += e * e;
        }
    }
    (loss / (n * sizes[layers]) as f64, closest_kink)
}

fn to_f64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&v| f64::from(v)).collect()
}

/// Checks `mse_grad` against finite differences for the parameters chosen
/// by `pick(tensor, index)`; returns how many were checked.
fn check(sizes: &[usize], seed: u64, n: usize, pick: impl Fn(usize, usize) -> bool) -> usize {
    let mlp = Mlp::new(sizes, seed);
    let out = sizes[sizes.len() - 1];
    let x = uniform(n * sizes[0], -1.0, 1.0, seed + 100);
    let y = uniform(n * out, -1.0, 1.0, seed + 200);
    let (loss, grads) = mse_grad(&mlp, &x, &y, n);

    let mut params: Vec<Vec<f64>> = mlp.params().iter().map(|p| to_f64(p)).collect();
    let (x64, y64) = (to_f64(&x), to_f64(&y));
    let (ref_loss, closest_kink) = reference(sizes, &params, &x64, &y64, n);
    assert!(
        closest_kink > 1e-4,
        "test setup: a pre-activation is {closest_kink:e} from a ReLU kink; pick another seed"
    );
    assert!(
        (f64::from(loss) - ref_loss).abs() <= 1e-5 * ref_loss,
        "loss {loss} vs f64 reference {ref_loss}"
    );

    let h = 1e-6;
    let mut checked = 0;
    for t in 0..params.len() {
        let largest = grads[t].iter().fold(0.0f64, |m, g| m.max(f64::from(g.abs())));
        for k in 0..params[t].len() {
            if !pick(t, k) {
                continue;
            }
            let saved = params[t][k];
            params[t][k] = saved + h;
            let plus = reference(sizes, &params, &x64, &y64, n).0;
            params[t][k] = saved - h;
            let minus = reference(sizes, &params, &x64, &y64, n).0;
            params[t][k] = saved;
            let numeric = (plus - minus) / (2.0 * h);
            let analytic = f64::from(grads[t][k]);
            let tol = 1e-4 * numeric.abs() + 1e-5 * largest;
            assert!(
                (analytic - numeric).abs() <= tol,
                "tensor {t} (w0, b0, w1, …) index {k}: analytic {analytic:e}, finite difference {numeric:e}"
            );
            checked += 1;
        }
    }
    checked
}

#[test]
fn every_gradient_of_a_small_net_matches_finite_differences() {
    let sizes = [3, 7, 5, 2];
    let checked = check(&sizes, 1, 6, |_, _| true);
    assert_eq!(checked, Mlp::new(&sizes, 1).num_params());
}

#[test]
fn sampled_gradients_of_the_chapter_sized_net_match_finite_differences() {
    // Every bias of the small layers, and a spread of the rest.
    let checked = check(&[10, 256, 256, 2], 3, 4, |t, k| t >= 4 || k % 97 == 0);
    assert!(checked > 700, "only {checked} parameters checked");
}

#[test]
fn loss_and_gradients_match_a_hand_computed_case() {
    // One linear unit, w = 2, b = 1, inputs 1 and 2, targets 0:
    // predictions 3 and 5, MSE = (9 + 25) / 2 = 17;
    // ∂L/∂ŷ = 2ŷ / 2 = ŷ, so ∂L/∂w = 3·1 + 5·2 = 13 and ∂L/∂b = 3 + 5 = 8.
    let mlp = Mlp::from_params(&[1, 1], vec![vec![2.0], vec![1.0]]).unwrap();
    let (loss, grads) = mse_grad(&mlp, &[1.0, 2.0], &[0.0, 0.0], 2);
    assert_eq!(loss, 17.0);
    assert_eq!(grads, vec![vec![13.0], vec![8.0]]);
}

#[test]
fn loss_is_the_mean_over_batch_and_output_dims() {
    // Zero weights and biases predict 0, so the loss is the mean of y².
    let mlp =
        Mlp::from_params(&[1, 3, 2], vec![vec![0.0; 3], vec![0.0; 3], vec![0.0; 6], vec![0.0; 2]])
            .unwrap();
    let y = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 3 rows × 2 outputs
    let (loss, _) = mse_grad(&mlp, &[0.0; 3], &y, 3);
    assert_eq!(loss, 91.0 / 6.0);
}

#[test]
#[should_panic(expected = "mse_grad: y has 3 values, but n = 2 rows of 2 targets need 4")]
fn mse_grad_panics_on_mismatched_targets() {
    mse_grad(&Mlp::new(&[1, 2], 0), &[0.0, 0.0], &[0.0; 3], 2);
}
