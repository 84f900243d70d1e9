//! Generated assets regenerate to what is committed: the bindings that the examples write.

use std::path::Path;

use facefactor::rig::Binding;

use crate::util::ict_dir;

#[path = "../../examples/hprc_binding.rs"]
mod hprc_binding;
#[path = "../../examples/ict_binding.rs"]
mod ict_binding;

fn committed(name: &str) -> Binding {
    Binding::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings").join(name)).unwrap()
}

#[test]
fn the_default_heads_hprc_binding_is_the_librarys() {
    assert_eq!(
        committed("default-face-hprc.json"),
        facefactor::synth::default_face_hprc_binding(),
        "regenerate with `cargo run --example hprc_binding > assets/bindings/default-face-hprc.json`"
    );
}

#[test]
fn the_ict_bindings_regenerate_to_what_is_committed() {
    let Some(dir) = ict_dir() else { return };
    let layout = ict_binding::binding(&dir).unwrap();
    let committed_layout = committed("ict-facekit.json");
    let differ: Vec<&str> = committed_layout
        .markers
        .iter()
        .zip(&layout.markers)
        .filter(|(a, b)| a != b)
        .map(|(a, _)| a.name.as_str())
        .collect();
    assert!(differ.is_empty(), "markers {differ:?} differ");
    assert_eq!(
        committed_layout, layout,
        "regenerate with `cargo run --example ict_binding -- ../shared/data/ict-facekit > assets/bindings/ict-facekit.json`"
    );
    assert_eq!(
        committed("ict-facekit-hprc.json"),
        hprc_binding::ict(&layout),
        "regenerate with `cargo run --example hprc_binding -- ict > assets/bindings/ict-facekit-hprc.json`"
    );
}
