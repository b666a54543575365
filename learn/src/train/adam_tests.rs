//! Unit tests of [`Adam`] against closed forms.

use tch::{Kind, Tensor};

use super::Adam;

/// A parameter with gradient `g` (the gradient of `sum(g * p)`).
fn with_grad(p: &Tensor, g: &Tensor) {
    let loss = (p * g).sum(Kind::Float);
    loss.backward();
}

/// With a constant gradient the bias-corrected moments are `g` and `g^2`
/// exactly, so every step moves `p` by `-lr g / (|g| + eps)`; after `k`
/// steps `p = p0 - k lr g / (|g| + eps)`. The moments themselves are
/// `(1 - b1^k) g` and `(1 - b2^k) g^2`.
#[test]
fn constant_gradient_closed_form() {
    let (b1, b2, eps, lr) = (0.9, 0.999, 1e-8, 1e-2);
    let p0 = [0.5f32, -1.0, 2.0, 0.0];
    let g = [0.3f32, -2.0, 1e-3, 4.0];
    let p = Tensor::from_slice(&p0).set_requires_grad(true);
    let gt = Tensor::from_slice(&g);
    let params = vec![("w".to_string(), p.shallow_clone())];
    let mut adam = Adam::new([b1, b2], eps);
    let steps = 5;
    for _ in 0..steps {
        with_grad(&p, &gt);
        adam.step(&params, lr, 0.0);
        assert_eq!(
            p.grad().abs().sum(Kind::Float).double_value(&[]),
            0.0,
            "gradient zeroed"
        );
    }
    let st = &adam.state["w"];
    assert_eq!(st.step, steps as u64);
    for i in 0..4 {
        let (gi, ai) = (g[i] as f64, p0[i] as f64);
        let want_p = ai - steps as f64 * lr * gi / (gi.abs() + eps);
        let got_p = p.double_value(&[i as i64]);
        assert!((got_p - want_p).abs() < 1e-6, "p[{i}] {got_p} vs {want_p}");
        let want_m = (1.0 - b1.powi(steps)) * gi;
        let want_v = (1.0 - b2.powi(steps)) * gi * gi;
        let (m, v) = (
            st.m.double_value(&[i as i64]),
            st.v.double_value(&[i as i64]),
        );
        assert!(
            (m - want_m).abs() <= 1e-6 * want_m.abs().max(1e-6),
            "m[{i}] {m} vs {want_m}"
        );
        assert!(
            (v - want_v).abs() <= 1e-5 * want_v.abs().max(1e-9),
            "v[{i}] {v} vs {want_v}"
        );
    }
}

/// Clipping scales the whole gradient to norm `clip` before the moments see
/// it: the first moment after one step is `(1 - b1) g clip / |g|`.
#[test]
fn clip_scales_the_first_moment() {
    let g = [3.0f32, 4.0]; // norm 5
    let p = Tensor::from_slice(&[0.0f32, 0.0]).set_requires_grad(true);
    let params = vec![("w".to_string(), p.shallow_clone())];
    let mut adam = Adam::new([0.9, 0.999], 1e-8);
    with_grad(&p, &Tensor::from_slice(&g));
    adam.step(&params, 1e-3, 1.0);
    for (i, gi) in g.iter().enumerate() {
        let want = 0.1 * *gi as f64 / (5.0 + 1e-6);
        let m = adam.state["w"].m.double_value(&[i as i64]);
        assert!((m - want).abs() < 1e-7, "m[{i}] {m} vs {want}");
    }
}

/// A zero learning rate moves nothing but still counts the step.
#[test]
fn zero_learning_rate_keeps_the_parameter() {
    let p = Tensor::from_slice(&[1.0f32, -2.0]).set_requires_grad(true);
    let params = vec![("w".to_string(), p.shallow_clone())];
    let mut adam = Adam::new([0.9, 0.999], 1e-8);
    with_grad(&p, &Tensor::from_slice(&[1.0f32, 1.0]));
    adam.step(&params, 0.0, 0.0);
    assert_eq!(
        Vec::<f32>::try_from(&p.detach()).unwrap_or_default(),
        vec![1.0, -2.0]
    );
    assert_eq!(adam.state["w"].step, 1);
}
