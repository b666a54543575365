//! Every intervention's name reads back as the same intervention.

use super::Intervention;

#[test]
fn every_display_name_parses_back() {
    let all = [
        Intervention::Dual,
        Intervention::FirstViewOnly,
        Intervention::SecondViewOnly,
        Intervention::ZeroImages,
        Intervention::IdSwap,
        Intervention::ColourPerm,
        Intervention::IdPerm,
        Intervention::JointPerm,
        Intervention::Branches(1),
        Intervention::Branches(3),
    ];
    for i in all {
        let name = i.to_string();
        assert_eq!(name.parse::<Intervention>(), Ok(i), "{name}");
        // The serde form is the same name (eval.json stores it).
        let json = serde_json::to_string(&i).unwrap();
        assert_eq!(json, format!("\"{name}\""));
        assert_eq!(serde_json::from_str::<Intervention>(&json).unwrap(), i);
    }
    assert!("branches-0".parse::<Intervention>().is_err());
    assert!("colour".parse::<Intervention>().is_err());
}
