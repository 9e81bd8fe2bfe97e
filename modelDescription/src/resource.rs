//! `fmuResourceLocation` (FMI 2.0 section 2.1.5): a URI of the FMU's `resources/` folder.
//! Accepted: `file:///path`, `file:/path`, `file://localhost/path`, percent-encoding
//! (`%20`), a plain absolute path, and NULL (no resources).

use std::path::PathBuf;

fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s
                .get(i + 1..i + 3)
                .filter(|h| h.len() == 2)
                .ok_or_else(|| format!("truncated percent-escape at byte {i}"))?;
            let v = u8::from_str_radix(hex, 16)
                .map_err(|_| format!("bad percent-escape '%{hex}' at byte {i}"))?;
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "decoded path is not UTF-8".to_string())
}

/// Parses a resource location into a local directory path (None for NULL/empty).
pub fn parse_resource_location(uri: Option<&str>) -> Result<Option<PathBuf>, String> {
    let Some(uri) = uri.map(str::trim).filter(|s| !s.is_empty()) else {
        return Ok(None);
    };
    let rest = if let Some(r) = uri.strip_prefix("file://") {
        // file://host/path: only an empty host or localhost is local.
        if r.starts_with('/') {
            r.to_string()
        } else if let Some(p) = r.strip_prefix("localhost") {
            if !p.starts_with('/') {
                return Err(format!("resource location '{uri}': no path after the host"));
            }
            p.to_string()
        } else {
            let host = r.split('/').next().unwrap_or("");
            return Err(format!(
                "resource location '{uri}': host '{host}' is not local"
            ));
        }
    } else if let Some(r) = uri.strip_prefix("file:") {
        if !r.starts_with('/') {
            return Err(format!("resource location '{uri}': path is not absolute"));
        }
        r.to_string()
    } else if uri.starts_with('/') {
        uri.to_string()
    } else {
        return Err(format!(
            "resource location '{uri}': not a file: URI or an absolute path"
        ));
    };
    let rest = rest.split(['?', '#']).next().unwrap_or("");
    let path = percent_decode(rest).map_err(|e| format!("resource location '{uri}': {e}"))?;
    Ok(Some(PathBuf::from(path)))
}
