//! `EpisodeViews` draws the views of stored episodes again: with no
//! relabelling the stored PNGs come back pixel for pixel (and byte for byte),
//! and swapping two ids swaps the two objects' identity colours where they
//! are drawn, checked at their projected centres with the camera models and
//! the `UNIQUE` table.

use std::collections::BTreeMap;

use image::RgbImage;
use vtla::camera::{ImageProjection, PandaView, RasterFrame};
use vtla::episode::{Dataset, Episode};
use vtla::palette::{Palette, UNIQUE};
use vtla::scene::SceneObject;
use vtla_datagen::episode::{DatasetConfig, PaletteChoice};
use vtla_sim::render::{EpisodeViews, RenderError};

use crate::episode_roundtrip::{fast_panda, make};

fn antmaze(records: u64) -> DatasetConfig {
    DatasetConfig {
        domain: vtla::episode::Domain::Antmaze,
        records,
        seed: 9,
        palette: PaletteChoice::Both,
        ..DatasetConfig::default()
    }
}

fn episodes(cfg: &DatasetConfig) -> (tempfile::TempDir, Vec<Episode>) {
    let tmp = tempfile::tempdir().unwrap();
    make(tmp.path(), cfg, 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    let eps: Vec<Episode> = (0..ds.len()).map(|k| ds.get(k).unwrap()).collect();
    assert!(!eps.is_empty());
    (tmp, eps)
}

/// Residual of fitting `pixel` as `s * colour` with the best `s` in 0..=1:
/// near 0 when `pixel` is `colour` under some Lambert shading (the palette's
/// shading-invariant difference). Also returns `s`.
fn shade_fit(pixel: [u8; 3], colour: [u8; 3]) -> (f64, f64) {
    let p = pixel.map(f64::from);
    let c = colour.map(f64::from);
    let cc: f64 = c.iter().map(|x| x * x).sum();
    let s = (p.iter().zip(&c).map(|(x, y)| x * y).sum::<f64>() / cc).clamp(0.0, 1.0);
    let r = p
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - s * y).powi(2))
        .sum::<f64>()
        .sqrt();
    (r, s)
}

/// Rounding one shaded 8-bit colour moves it by at most half a level a channel.
const SHADE_TOLERANCE: f64 = 2.0;

fn swap(a: u32, b: u32) -> BTreeMap<u32, u32> {
    BTreeMap::from([(a, b), (b, a)])
}

fn rgb(img: &RgbImage, (col, row): (u32, u32)) -> [u8; 3] {
    img.get_pixel(col, row).0
}

/// Every stored image of `ep` (view x palette, the map under `none`) equals
/// the re-render of its view in that palette, decoded and as PNG bytes.
fn assert_reproduces_stored_images(views: &mut EpisodeViews, ep: &Episode) -> usize {
    let identity = BTreeMap::new();
    let mut compared = 0;
    for palette in [Palette::Unique, Palette::Legacy] {
        let images = views.render(ep, palette, &identity).unwrap();
        let pngs = views.render_png(ep, palette, &identity).unwrap();
        assert_eq!(images.len(), ep.record.views.len());
        assert_eq!(pngs.len(), ep.record.views.len());
        for ((v, img), png) in ep.record.views.iter().zip(&images).zip(&pngs) {
            let stored = ep
                .image(&v.name, palette.name())
                .or_else(|| ep.image(&v.name, "none"))
                .unwrap();
            let decoded = stored.decode(ep.index()).unwrap();
            assert_eq!(decoded.dimensions(), (v.width, v.height));
            assert!(
                decoded == *img,
                "record {} view {} palette {}: pixels differ",
                ep.index(),
                v.name,
                palette.name()
            );
            assert!(
                *png == stored.png,
                "record {} view {}: PNG bytes",
                ep.index(),
                v.name
            );
            compared += 1;
        }
    }
    compared
}

#[test]
fn rerender_reproduces_stored_panda_and_antmaze_images_in_both_palettes() {
    let mut views = EpisodeViews::new();
    let mut compared = 0;
    for cfg in [fast_panda(3), antmaze(2)] {
        let (_tmp, eps) = episodes(&cfg);
        for ep in &eps {
            // Both palettes are stored for every palette-dependent view.
            for v in &ep.record.views {
                let names: Vec<&str> = v.images.keys().map(String::as_str).collect();
                assert!(
                    names == ["legacy", "unique"] || names == ["none"],
                    "{names:?}"
                );
            }
            compared += assert_reproduces_stored_images(&mut views, ep);
        }
    }
    // Panda: >= 1 record x 2 views x 2 palettes; AntMaze the same.
    assert!(compared >= 8, "{compared}");
}

#[test]
fn rerender_follows_each_episodes_resolution() {
    let mut views = EpisodeViews::new();
    let mut small = fast_panda(1);
    small.resolution = 32;
    for cfg in [fast_panda(1), small.clone(), fast_panda(1)] {
        let (_tmp, eps) = episodes(&cfg);
        for ep in &eps {
            assert_reproduces_stored_images(&mut views, ep);
        }
    }
    let mut ant = antmaze(1);
    ant.resolution = 48;
    let (_tmp, eps) = episodes(&ant);
    let images = views
        .render(&eps[0], Palette::Unique, &BTreeMap::new())
        .unwrap();
    assert!(images.iter().all(|i| i.dimensions() == (48, 48)));
    assert_reproduces_stored_images(&mut views, &eps[0]);
}

fn view_index(ep: &Episode, name: &str) -> usize {
    ep.record.views.iter().position(|v| v.name == name).unwrap()
}

/// Whether two AntMaze discs share any point.
fn discs_overlap(objects: &[SceneObject]) -> bool {
    objects.iter().enumerate().any(|(i, p)| {
        objects[i + 1..].iter().any(|q| {
            let d =
                ((p.centre[0] - q.centre[0]).powi(2) + (p.centre[1] - q.centre[1]).powi(2)).sqrt();
            d <= p.size + q.size
        })
    })
}

#[test]
fn swapping_two_ids_swaps_their_colours_in_the_antmaze_targets_raster() {
    let (_tmp, eps) = episodes(&antmaze(3));
    let mut views = EpisodeViews::new();
    let (mut checked, mut whole) = (0, 0);
    for ep in &eps {
        let objects = &ep.record.objects;
        if objects.len() < 2 {
            continue;
        }
        let (a, b) = (&objects[0], &objects[1]);
        let (targets, map) = (view_index(ep, "targets"), view_index(ep, "map"));
        let before = views.render(ep, Palette::Unique, &BTreeMap::new()).unwrap();
        let after = views
            .render(ep, Palette::Unique, &swap(a.id, b.id))
            .unwrap();
        assert!(before[map] == after[map], "the map has no objects");
        let v = &ep.record.views[targets];
        let frame = RasterFrame::antmaze(v.width, v.height).unwrap();
        let (ca, cb) = (UNIQUE[a.id as usize], UNIQUE[b.id as usize]);
        for (o, was, now) in [(a, ca, cb), (b, cb, ca)] {
            let px = frame.pixel(o.centre).unwrap();
            assert_eq!(rgb(&before[targets], px), was, "O{} before", o.id);
            assert_eq!(rgb(&after[targets], px), now, "O{} after", o.id);
        }
        if !discs_overlap(objects) {
            // Every pixel: A's colour <-> B's colour, everything else kept.
            for (p, q) in before[targets].pixels().zip(after[targets].pixels()) {
                let want = match p.0 {
                    c if c == ca => cb,
                    c if c == cb => ca,
                    c => c,
                };
                assert_eq!(q.0, want);
            }
            whole += 1;
        }
        checked += 1;
    }
    assert!(
        checked >= 1 && whole >= 1,
        "{checked} records, {whole} compared whole"
    );
}

#[test]
fn swapping_two_ids_swaps_their_shaded_colours_in_the_panda_views() {
    let (_tmp, eps) = episodes(&fast_panda(3));
    let mut views = EpisodeViews::new();
    let mut checked = 0;
    for ep in &eps {
        let objects = &ep.record.objects;
        assert!(objects.len() >= 2, "a target and an obstacle");
        let mut changed = 0;
        let (a, b) = (&objects[0], &objects[1]);
        let (ca, cb) = (UNIQUE[a.id as usize], UNIQUE[b.id as usize]);
        let before = views.render(ep, Palette::Unique, &BTreeMap::new()).unwrap();
        let after = views
            .render(ep, Palette::Unique, &swap(a.id, b.id))
            .unwrap();
        for (k, v) in ep.record.views.iter().enumerate() {
            let cam = PandaView::ALL
                .into_iter()
                .find(|p| p.name() == v.name)
                .unwrap()
                .camera(v.width, v.height)
                .unwrap();
            for (o, was, now) in [(a, ca, cb), (b, cb, ca)] {
                let Some(px) = cam.pixel(o.centre) else {
                    continue;
                };
                let (r0, s0) = shade_fit(rgb(&before[k], px), was);
                if r0 > SHADE_TOLERANCE {
                    continue; // hidden behind the robot or another object
                }
                let (r1, s1) = shade_fit(rgb(&after[k], px), now);
                assert!(
                    r1 <= SHADE_TOLERANCE,
                    "record {} {} O{}: {:?} is not a shade of {now:?}",
                    ep.index(),
                    v.name,
                    o.id,
                    rgb(&after[k], px)
                );
                // Same surface, same light: the same shading factor.
                assert!((s0 - s1).abs() < 0.02, "shading {s0} vs {s1}");
                checked += 1;
            }
            // Only pixels of A or B change.
            for (p, q) in before[k].pixels().zip(after[k].pixels()) {
                if p != q {
                    changed += 1;
                    let near_a = shade_fit(p.0, ca).0 <= SHADE_TOLERANCE;
                    let near_b = shade_fit(p.0, cb).0 <= SHADE_TOLERANCE;
                    assert!(near_a || near_b, "{} changed at a {:?} pixel", v.name, p.0);
                }
            }
        }
        assert!(changed > 0, "record {}: nothing changed", ep.index());
    }
    assert!(checked >= 2, "{checked} visible object centres");
}

#[test]
fn rerender_refuses_views_it_does_not_draw() {
    let (_tmp, eps) = episodes(&antmaze(1));
    let mut views = EpisodeViews::new();
    let none = BTreeMap::new();
    let mut ep = eps[0].clone();
    ep.record.views[0].raster_rect = Some([0.0, 1.0, 0.0, 1.0]);
    let err = views.render(&ep, Palette::Unique, &none).unwrap_err();
    assert!(matches!(err, RenderError::EpisodeView { .. }), "{err}");
    let mut ep = eps[0].clone();
    ep.record.views[1].name = "elevation".into();
    let err = views.render(&ep, Palette::Unique, &none).unwrap_err();
    assert!(err.to_string().contains("\"elevation\""), "{err}");
    let mut ep = eps[0].clone();
    ep.record.views[1].height += 1;
    assert!(views.render(&ep, Palette::Unique, &none).is_err());
    // Panda: a calibration of another camera.
    let (_tmp, eps) = episodes(&fast_panda(1));
    let mut ep = eps[0].clone();
    if let Some(c) = ep.record.views[1].calibration.as_mut() {
        c.K[0] *= 1.01;
    }
    let err = views.render(&ep, Palette::Unique, &none).unwrap_err();
    assert!(err.to_string().contains("calibration"), "{err}");
    assert!(views.render(&eps[0], Palette::Unique, &none).is_ok());
}
