//! Writes `assets/bindings/default-face-hprc.json`: the default face bound to the HPRC EMA sensors
//! (see `synth::default_face_hprc_binding`).
//!
//! `cargo run --example hprc_binding > assets/bindings/default-face-hprc.json`

fn main() -> anyhow::Result<()> {
    let binding = facefactor::synth::default_face_hprc_binding();
    println!("{}", serde_json::to_string_pretty(&binding)?);
    Ok(())
}
