//! `docgen [--check]`: rewrite (or check) the parameter tables of `docs/nodes/*.md`.

fn main() -> anyhow::Result<()> {
    let check = std::env::args().any(|a| a == "--check");
    let stale = docgen::update(&docgen::docs_dir(), !check)?;
    for p in &stale {
        println!("{} {}", if check { "stale:" } else { "wrote" }, p.display());
    }
    anyhow::ensure!(
        !check || stale.is_empty(),
        "the parameter tables differ from the declarations: run `cargo run -p docgen`"
    );
    if stale.is_empty() {
        println!("parameter tables up to date");
    }
    Ok(())
}
