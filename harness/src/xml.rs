//! What settle writes as XML (SVG plots, FMU model descriptions) shares.

/// `text` with XML's special characters escaped, for element text and
/// double-quoted attributes.
pub(crate) fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
