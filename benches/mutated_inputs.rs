//! The long run of the property-based robustness tests (`tests/mutated_inputs.rs`): 25 000
//! mutated inputs per format (OBJ, scene TOML, glTF, Htex layout, UV layout), 125 000 in all; any panic, hang
//! (> 20 s) or non-finite reference pixel fails the run with the shrunk input. Cases are random
//! (the tests run a fixed sequence).
//!
//! `cargo bench --bench mutated_inputs [-- CASES_PER_FORMAT]`
#[path = "../tests/mutate/mod.rs"]
mod mutate;

fn main() {
    let cases: u32 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(25_000);
    mutate::RANDOM.store(true, std::sync::atomic::Ordering::Relaxed);
    let t = std::time::Instant::now();
    println!("obj:    {}", mutate::obj(cases).summary());
    println!("scene:  {}", mutate::scene(cases).summary());
    println!("gltf:   {}", mutate::gltf(cases).summary());
    println!("layout: {}", mutate::layout(cases).summary());
    println!("uv layout: {}", mutate::uv_layout(cases).summary());
    println!("{} cases in {:.0} s", 5 * cases as u64, t.elapsed().as_secs_f64());
}
