//! Mutated real and generated files: readers return, they never panic.

use ballbar_data::{b5r, csv, json};
use proptest::prelude::*;

use crate::support::{real_bytes, sample_test};

#[derive(Clone, Debug)]
enum Mutation {
    Truncate(prop::sample::Index),
    Delete(prop::sample::Index, usize),
    Insert(prop::sample::Index, Vec<u8>),
    Replace(prop::sample::Index, u8),
    Duplicate(prop::sample::Index, prop::sample::Index),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let tokens = prop_oneof![
        proptest::collection::vec(any::<u8>(), 1..8),
        prop::sample::select(vec![
            b"<".to_vec(),
            b">".to_vec(),
            b"</READINGS>".to_vec(),
            b"&amp;".to_vec(),
            b"&#0;".to_vec(),
            b"NaN".to_vec(),
            b"-".to_vec(),
            b"\"".to_vec(),
            b"<![CDATA[".to_vec(),
            b"99999999999".to_vec(),
            b",".to_vec(),
            b"\n".to_vec(),
            b"CW".to_vec(),
            b"{".to_vec(),
            b"e400".to_vec(),
        ]),
    ];
    prop_oneof![
        any::<prop::sample::Index>().prop_map(Mutation::Truncate),
        (any::<prop::sample::Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<prop::sample::Index>(), tokens).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Replace(i, b)),
        (any::<prop::sample::Index>(), any::<prop::sample::Index>())
            .prop_map(|(i, j)| Mutation::Duplicate(i, j)),
    ]
}

fn apply(mut data: Vec<u8>, muts: &[Mutation]) -> Vec<u8> {
    for m in muts {
        if data.is_empty() {
            break;
        }
        match m {
            Mutation::Truncate(i) => data.truncate(i.index(data.len())),
            Mutation::Delete(i, n) => {
                let s = i.index(data.len());
                let e = (s + n).min(data.len());
                data.drain(s..e);
            }
            Mutation::Insert(i, b) => {
                let s = i.index(data.len());
                data.splice(s..s, b.iter().copied());
            }
            Mutation::Replace(i, b) => {
                let s = i.index(data.len());
                data[s] = *b;
            }
            Mutation::Duplicate(i, j) => {
                let (a, b) = (i.index(data.len()), j.index(data.len()));
                let (a, b) = (a.min(b), a.max(b).min(a + 200));
                let chunk = data[a..b].to_vec();
                data.splice(a..a, chunk);
            }
        }
    }
    data
}

/// Reads and, when that succeeds, writes and reads again: the result must be
/// the same test (or the writer must refuse it with an error).
fn check_b5r(data: &[u8]) {
    if let Ok(t) = b5r::from_slice(data) {
        let text = b5r::to_string(&t).expect("a test that was read can be written");
        assert_eq!(b5r::from_str(&text).expect("written text reads back"), t);
    }
}

fn check_csv(data: &[u8]) {
    let _ = csv::from_slice_with(data, &csv::CsvOptions::default());
}

fn check_json(data: &[u8]) {
    let _ = json::from_slice(data);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn mutated_real_file_never_panics(muts in proptest::collection::vec(mutation(), 1..4)) {
        // Without the real file, a generated file of the same layout.
        let base = real_bytes().unwrap_or_else(|| b5r::to_string(&sample_test()).unwrap().into_bytes());
        check_b5r(&apply(base, &muts));
    }

    #[test]
    fn mutated_generated_files_never_panic(muts in proptest::collection::vec(mutation(), 1..4)) {
        let t = sample_test();
        check_b5r(&apply(b5r::to_string(&t).unwrap().into_bytes(), &muts));
        check_csv(&apply(csv::to_string(&t).unwrap().into_bytes(), &muts));
        check_json(&apply(json::to_string(&t).unwrap().into_bytes(), &muts));
    }

    #[test]
    fn arbitrary_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..256)) {
        check_b5r(&data);
        check_csv(&data);
        check_json(&data);
    }
}
