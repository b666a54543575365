//! Bugs a new user found: plot tick labels and interventions of the other
//! domain.

use vtla::episode::Domain;
use vtla_learn::eval::Intervention;
use vtla_learn::plot::{log2_ticks, tick_label};

#[test]
fn success_axis_labels_each_power_of_two_once() {
    let labels: Vec<String> = log2_ticks(1024.0)
        .iter()
        .map(|x| format!("{}", 2f64.powf(*x).round() as u64))
        .collect();
    assert_eq!(
        labels,
        [
            "1", "2", "4", "8", "16", "32", "64", "128", "256", "512", "1024"
        ]
    );
    assert_eq!(log2_ticks(256.0).len(), 9);
}

#[test]
fn loss_axis_labels_are_distinct() {
    // The reported figure printed two ticks near 10 (9.96 and 10.04) both as "10.0".
    let labels: Vec<String> = [9.96, 10.04, 1.0, 2.0, 50.0, 0.005, 0.01, 0.2, 0.0125]
        .iter()
        .map(|v| tick_label(*v))
        .collect();
    assert_eq!(
        labels,
        [
            "9.96", "10", "1", "2", "50", "0.005", "0.01", "0.2", "0.0125"
        ]
    );
}

#[test]
fn interventions_of_the_other_domain_are_refused() {
    let e = Intervention::parse_for("map-only", Domain::Panda).unwrap_err();
    assert!(
        e.contains("custom-only") && e.contains("birds-eye-only"),
        "{e}"
    );
    let e = Intervention::parse_for("birds-eye-only", Domain::Antmaze).unwrap_err();
    assert!(e.contains("map-only") && e.contains("targets-only"), "{e}");
    assert_eq!(
        Intervention::parse_for("map-only", Domain::Antmaze),
        Ok(Intervention::FirstViewOnly)
    );
    assert_eq!(
        Intervention::parse_for("custom-only", Domain::Panda),
        Ok(Intervention::FirstViewOnly)
    );
    assert_eq!(
        Intervention::parse_for("second-view-only", Domain::Panda),
        Ok(Intervention::SecondViewOnly)
    );
}

#[test]
fn a_missing_palette_is_an_error_naming_what_the_view_has() {
    let ds = vtla::episode::Dataset::open(crate::fixture::antmaze()).unwrap();
    let ep = ds.record(ds.entries()[0].record).unwrap();
    // The map view has no identity colours ("none") and serves every palette.
    let map = &ep.record.views[0].name;
    assert!(vtla_learn::data::view_image(&ep, map, vtla::palette::Palette::Legacy).is_ok());
    let targets = &ep.record.views[1].name;
    let e = vtla_learn::data::view_image(&ep, targets, vtla::palette::Palette::Legacy).unwrap_err();
    assert!(e.contains("has no legacy image (it has: unique)"), "{e}");
    let e = vtla_learn::data::view_images(&ep, vtla::palette::Palette::Legacy, 16).unwrap_err();
    assert!(e.contains(targets), "{e}");
}
