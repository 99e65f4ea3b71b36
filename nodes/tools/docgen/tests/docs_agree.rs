//! The parameter reference pages say what the nodes declare.

#[test]
fn every_node_page_carries_the_parameter_table_its_declarations_generate() {
    let stale = docgen::update(&docgen::docs_dir(), false).unwrap();
    assert!(stale.is_empty(), "stale parameter tables in {stale:?}: run `cargo run -p docgen`");
}

#[test]
fn a_changed_declaration_shows_in_the_generated_table() {
    let page = format!("# x\n{}\nSTALE TABLE\n{}\nafter\n", docgen::BEGIN, docgen::END);
    let tables = docgen::tables();
    let (_, table) = tables.iter().find(|(n, _)| *n == "arm_impedance").unwrap();
    let new = docgen::with_table(&page, table).unwrap();
    assert!(
        new.contains("| `stiffness_nm_per_rad` | double array | [20, 50, 15, 25, 2.5] | Nm/rad | 0 .. 500 | yes |"),
        "{new}"
    );
    assert!(new.contains("| `use_sim_time` | bool | false |"), "{new}");
    assert!(new.ends_with(&format!("{}\nafter\n", docgen::END)) && !new.contains("STALE TABLE"));
    assert!(docgen::with_table("no markers", table).is_err());
}
