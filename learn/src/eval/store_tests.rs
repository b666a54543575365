//! Unit tests of the evaluation store's torn-line recovery.

use super::read_results;

/// One `tasks.jsonl` line for record `record` (the fields of a
/// [`super::TaskResult`], written by hand).
fn line(record: u64) -> String {
    serde_json::json!({
        "key": {"dataset": "0123456789abcdef", "record": record, "formula_id": "f"},
        "family": 0, "seed": 1007, "ks": [1, 2], "success": [false, true],
        "first_success": 1, "strict_success": null, "first_strict": null,
        "best_robustness": 0.25, "best_index": 1, "sampling_s": 0.5,
        "scoring_s": 0.01, "strict_s": 0.0, "intervened": false,
        "best_trajectory": [[0.0, 1.0]],
    })
    .to_string()
}

#[test]
fn a_torn_last_line_is_dropped_and_the_file_cut_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tasks.jsonl");
    let good = format!("{}\n{}\n", line(3), line(4));
    let torn = &line(5)[..40];
    std::fs::write(&path, format!("{good}{torn}")).unwrap();
    let results = read_results(dir.path()).unwrap();
    assert_eq!(
        results.iter().map(|r| r.key.record).collect::<Vec<_>>(),
        [3, 4]
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), good);
    // A complete last line without its newline is torn too.
    std::fs::write(&path, format!("{good}{}", line(5))).unwrap();
    assert_eq!(read_results(dir.path()).unwrap().len(), 2);
    assert_eq!(std::fs::read_to_string(&path).unwrap(), good);
}

#[test]
fn a_corrupt_earlier_line_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{}\nnot json\n{}\n", line(3), line(4));
    std::fs::write(dir.path().join("tasks.jsonl"), &text).unwrap();
    let err = read_results(dir.path()).unwrap_err().to_string();
    assert!(err.contains("tasks.jsonl line 2"), "{err}");
    // Nothing was cut.
    assert_eq!(
        std::fs::read_to_string(dir.path().join("tasks.jsonl")).unwrap(),
        text
    );
}

#[test]
fn a_missing_store_is_empty() {
    let dir = tempfile::tempdir().unwrap();
    assert!(read_results(dir.path()).unwrap().is_empty());
}
