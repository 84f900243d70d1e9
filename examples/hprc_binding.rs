//! Writes the HPRC EMA sensor bindings (see `synth::hprc_binding`): the default face's, and with
//! `ict` the ICT FaceKit head's, made from its layout binding.
//!
//! `cargo run --example hprc_binding > assets/bindings/default-face-hprc.json`
//! `cargo run --example hprc_binding -- ict > assets/bindings/ict-facekit-hprc.json`

use std::path::Path;

use facefactor::rig::Binding;

#[allow(dead_code)] // the test suite includes this file for `ict` alone
fn main() -> anyhow::Result<()> {
    let binding = match std::env::args().nth(1).as_deref() {
        None => facefactor::synth::default_face_hprc_binding(),
        Some("ict") => ict(&Binding::read(Path::new("assets/bindings/ict-facekit.json"))?),
        Some(other) => anyhow::bail!("unknown head `{other}` (expected nothing or `ict`)"),
    };
    print!("{}", binding.to_json());
    Ok(())
}

/// The ICT head's HPRC binding, from its layout binding (`assets/bindings/ict-facekit.json`).
pub fn ict(layout: &Binding) -> Binding {
    facefactor::synth::hprc_binding(
        layout,
        "ICT FaceKit generic_neutral_mesh.obj (MIT, USC ICT; not included), bound to the HPRC EMA sensors UL, LL, \
         ML, JAW, JAWL at its layout markers L4, L10, L1, D5, D3. Written by `cargo run --example hprc_binding -- ict`.",
    )
}
