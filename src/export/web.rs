//! The web page that plays an exported face with its audio (`facefactor export --html`): three.js
//! from an import map the user can point anywhere, the face driven by the audio clock.

/// three.js as the page loads it by default: the release this project is tested with, from a CDN.
pub const THREE_CDN: &str = "https://cdn.jsdelivr.net/npm/three@0.187.0/";

const TEMPLATE: &str = include_str!("../../assets/web/index.html");

/// The page for `face.glb` (and `audio.wav` when `audio`) beside it, loading three.js from
/// `three` (a URL or a path ending in `/`, holding `build/three.module.js` and `examples/jsm/`).
pub fn page(three: &str, audio: bool, title: &str) -> String {
    let base = if three.ends_with('/') { three.to_string() } else { format!("{three}/") };
    // JSON strings are valid JavaScript and import-map values; `<` is escaped so no value can end
    // the script element.
    let js = |s: &str| serde_json::to_string(s).expect("a string serialises").replace('<', "\\u003c");
    let html = title.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    TEMPLATE
        .replace("{{THREE_MODULE}}", &js(&format!("{base}build/three.module.js")))
        .replace("{{THREE_ADDONS}}", &js(&format!("{base}examples/jsm/")))
        .replace("{{AUDIO}}", &js(if audio { "audio.wav" } else { "" }))
        .replace("{{TITLE}}", &html)
}
