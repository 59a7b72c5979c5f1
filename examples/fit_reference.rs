//! Fit a shot file (default: the bundled example capsule) and print the summary.
//! `cargo run --release --example fit_reference -- [SHOT.toml] [FIT.toml]`

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let shot_path = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "ranges/examples/EX-CAP-01.toml".into());
    let shot = rangefit::input::load_shot(std::path::Path::new(&shot_path))?;
    let config = match args.get(2) {
        Some(p) => rangefit::fit::FitConfig::load(std::path::Path::new(p))?,
        None => rangefit::fit::FitConfig::default(),
    };
    let fit = rangefit::fit::fit_shot(&shot, &config)?;
    println!(
        "{}: {} in {} iterations, χ²_ν = {:.3}, {:.3} s",
        fit.shot, fit.status, fit.iterations, fit.reduced_chi2, fit.elapsed_s
    );
    for c in &fit.candidates_summary() {
        println!("  {c}");
    }
    for c in &fit.coefficients {
        let sigma = c.sigma.map_or("—".to_string(), |s| format!("{s:.5}"));
        println!("  {:10} {:>12.5} ± {sigma}", c.key, c.value);
    }
    Ok(())
}
