//! Fuzzes the STL text parser: arbitrary UTF-8 must never panic
//! `str::parse::<Formula>()`, and every formula that parses must print
//! (`Display`) to a text that parses back to the same formula and prints the
//! same again (the canonical form is a fixed point).

#![no_main]

use libfuzzer_sys::fuzz_target;
use vtla::stl::Formula;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(formula) = text.parse::<Formula>() else {
        return;
    };
    let printed = formula.to_string();
    let again: Formula = match printed.parse() {
        Ok(f) => f,
        Err(e) => panic!("printed form of {text:?} does not parse: {printed:?}\n{e}"),
    };
    assert_eq!(
        formula, again,
        "print/parse changed the formula: {text:?} printed as {printed:?}"
    );
    assert_eq!(
        again.to_string(),
        printed,
        "printing is not canonical for {text:?}"
    );
});
