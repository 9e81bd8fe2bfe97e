//! The guid of an FMU, derived from its description's content: SHA-256 of the
//! `modelDescription.xml` text written with an empty guid, its first 16 bytes formatted
//! `{8-4-4-4-12}` in lowercase hex. Same declarations, same guid; any change (a variable, a
//! start value, a unit, a description text), a different guid.

use sha2::{Digest, Sha256};

use crate::description::ModelDescription;

/// Formats the first 16 bytes of `digest` as `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`.
pub fn format_guid(digest: &[u8]) -> String {
    let h: String = digest.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    )
}

/// The content guid of a description (its own `guid` field is ignored).
pub fn content_guid(d: &ModelDescription) -> String {
    let xml = crate::xml::write_xml(d, "");
    format_guid(&Sha256::digest(xml.as_bytes()))
}

/// Whether `s` has the `{8-4-4-4-12}` hex form.
pub fn is_guid_form(s: &str) -> bool {
    let Some(inner) = s.strip_prefix('{').and_then(|x| x.strip_suffix('}')) else {
        return false;
    };
    let parts: Vec<&str> = inner.split('-').collect();
    parts.len() == 5
        && parts
            .iter()
            .zip([8, 4, 4, 4, 12])
            .all(|(p, n)| p.len() == n && p.chars().all(|c| c.is_ascii_hexdigit()))
}
