//! Property-based robustness (a short run; `cargo bench --bench mutated_inputs` runs 100 000
//! cases): mutated OBJ, glTF, scene and layout files (Htex and UV) never panic or hang, and whatever loads
//! renders finite pixels. `SHADEL_PROPTEST_CASES` sets the cases per property (default 512, a fixed sequence).
mod mutate;

fn cases() -> u32 {
    std::env::var("SHADEL_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(512)
}

#[test]
fn mutated_obj_files() {
    eprintln!("obj: {}", mutate::obj(cases()).summary());
}

#[test]
fn mutated_scene_files() {
    eprintln!("scene: {}", mutate::scene(cases()).summary());
}

#[test]
fn mutated_gltf_files() {
    eprintln!("gltf: {}", mutate::gltf(cases()).summary());
}

#[test]
fn mutated_layout_files() {
    eprintln!("layout: {}", mutate::layout(cases()).summary());
}

/// The mutator itself: edits change the input, and number replacement hits numbers.
#[test]
fn mutated_uv_layout_files() {
    eprintln!("uv layout: {}", mutate::uv_layout(cases()).summary());
}

#[test]
fn mutations_change_their_seed() {
    use mutate::{apply, Edit};
    let seed = b"v 1 2 3\nf 1 2 3\n";
    assert_eq!(apply(seed, &[Edit::ReplaceNumber { k: 1, with: "nan" }]), b"v 1 nan 3\nf 1 2 3\n");
    assert_eq!(apply(seed, &[Edit::DuplicateLine { at: 1 }]), b"v 1 2 3\nf 1 2 3\nf 1 2 3\n");
    assert_eq!(apply(seed, &[Edit::Truncate { at: 3 }]), b"v 1");
}
