//! The counts docs/reproduction.md quotes of the committed swept results are those the results give: the
//! table between the document's `counts` markers is the one `swimfsi::reproduce::counts::counts_table`
//! computes from `results/*/labels.csv` (`cargo run --release --example counts` prints it).

use std::path::Path;

const BEGIN: &str = "<!-- counts: begin (cargo run --release --example counts) -->\n";
const END: &str = "<!-- counts: end -->";

#[test]
fn the_documented_counts_are_those_of_the_committed_labels() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let table = swimfsi::reproduce::counts::counts_table(&root.join("results")).unwrap();
    let doc = std::fs::read_to_string(root.join("docs/reproduction.md")).unwrap();
    let start = doc
        .find(BEGIN)
        .expect("docs/reproduction.md has the counts' begin marker")
        + BEGIN.len();
    let end = start + doc[start..].find(END).expect("and their end marker");
    assert_eq!(
        doc[start..end].trim(),
        table.trim(),
        "docs/reproduction.md's counts differ from results/*/labels.csv: paste the example's table"
    );
}
