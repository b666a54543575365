//! The grounding audit's metrics against values computed by hand on a tiny
//! attention matrix (2 views of a 2 x 2 grid on 4 x 4 px images).

use vtla_learn::eval::{AuditLayout, head_metrics, js_divergence};

fn close(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-12, "{a} vs {b}");
}

#[test]
fn dominance_top5_swap_shift_and_localisation_by_hand() {
    // Tokens j = view * 4 + row * 2 + col; object 0 on {0, 4}, 1 on {1, 2}, 2 on {7}.
    let set = |js: &[usize]| (0..8).map(|j| js.contains(&j)).collect::<Vec<bool>>();
    let tokens = vec![set(&[0, 4]), set(&[1, 2]), set(&[7])];
    let pixels = vec![
        (0, vec![Some([1.0, 1.0]), None]),
        (1, vec![Some([2.0, 1.5]), None]),
        (2, vec![None, Some([3.0, 3.0])]),
    ];
    let layout = AuditLayout {
        ap_nodes: &[(0, 0), (1, 1)],
        visible: &[0, 1, 2],
        tokens: &tokens,
        swap: Some((0, 1)),
        pixels: &pixels,
        grid: 2,
        sizes: &[(4, 4), (4, 4)],
    };
    let att = vec![
        vec![0.26, 0.04, 0.03, 0.02, 0.09, 0.12, 0.13, 0.31],
        vec![0.30, 0.06, 0.05, 0.15, 0.20, 0.08, 0.09, 0.07],
    ];
    let swapped = vec![
        vec![0.05, 0.20, 0.15, 0.10, 0.05, 0.15, 0.10, 0.20],
        att[1].clone(),
    ];
    let m = head_metrics(&layout, &att, &swapped);
    // Node 0: masses 0.35 / 0.07 / 0.31, dominant; top-5 tokens 7, 0, 6, 5, 4 hold token 0.
    // Node 1: masses 0.50 / 0.11 / 0.07, not dominant; top-5 tokens 0, 4, 3, 6, 5 miss {1, 2}.
    close(m.dominance.unwrap(), 0.5);
    close(m.top5.unwrap(), 0.5);
    // Preference (m_X - m_Y) / (m_X + m_Y): node 0 from 0.28 / 0.42 to -0.25 / 0.45;
    // node 1 unchanged (shift 0).
    close(
        m.swap_shift.unwrap(),
        (0.28 / 0.42 + 0.25 / 0.45 + 0.0) / 2.0,
    );
    // Token centres in view 0 at (0.5, 0.5), (2.5, 0.5), (0.5, 2.5), (2.5, 2.5) px.
    let err = |a: [f64; 4], t: [f64; 2]| {
        let s: f64 = a.iter().sum();
        let cx = (a[0] * 0.5 + a[1] * 2.5 + a[2] * 0.5 + a[3] * 2.5) / s;
        let cy = (a[0] * 0.5 + a[1] * 0.5 + a[2] * 2.5 + a[3] * 2.5) / s;
        ((cx - t[0]).powi(2) + (cy - t[1]).powi(2)).sqrt()
    };
    let e0 = err([0.26, 0.04, 0.03, 0.02], [1.0, 1.0]);
    let e1 = err([0.30, 0.06, 0.05, 0.15], [2.0, 1.5]);
    close(
        e1,
        (0.75f64.powi(2) + (0.68f64 / 0.56 - 1.5).powi(2)).sqrt(),
    );
    close(m.loc_error_px.unwrap(), (e0 + e1) / 2.0);
}

#[test]
fn one_visible_object_has_no_dominance_and_no_swap_pair_no_shift() {
    let tokens = vec![vec![true, false, false, false]];
    let layout = AuditLayout {
        ap_nodes: &[(0, 0)],
        visible: &[0],
        tokens: &tokens,
        swap: None,
        pixels: &[],
        grid: 2,
        sizes: &[(4, 4)],
    };
    let att = vec![vec![0.1, 0.2, 0.3, 0.4]];
    let m = head_metrics(&layout, &att, &att);
    assert_eq!(m.dominance, None);
    assert_eq!(m.swap_shift, None);
    assert_eq!(m.loc_error_px, None);
    close(m.top5.unwrap(), 1.0);
}

#[test]
fn js_divergence_in_bits_by_hand() {
    close(js_divergence(&[1.0, 0.0], &[0.0, 1.0]), 1.0);
    close(js_divergence(&[0.5, 0.5], &[0.5, 0.5]), 0.0);
    // m = (0.75, 0.25): KL(p || m) = log2(4/3), KL(q || m) = (log2(2/3) + 1) / 2.
    let want = 0.5 * (4.0f64 / 3.0).log2() + 0.5 * 0.5 * ((2.0f64 / 3.0).log2() + 1.0);
    close(js_divergence(&[1.0, 0.0], &[0.5, 0.5]), want);
    // Unnormalised inputs are normalised first.
    close(js_divergence(&[2.0, 0.0], &[3.0, 3.0]), want);
}
