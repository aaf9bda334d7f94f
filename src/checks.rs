//! What the gate finds in a chapter's model: its records against its code and the ledger
//! ([`records`]), its page side against the records and the code ([`prose`]), and the
//! course's [`rules`].

pub mod prose;
pub mod records;
pub mod rules;

use crate::diagnostics::Finding;
use crate::model::snapshot::{Shared, Snapshot};
use crate::tree::chapter::ReadError;

/// What the gate finds in `snap`'s chapter, its lock aside: what reading it found, then
/// its measured side, its page side and the course's rules (a broken course file is
/// reported by every chapter). Rendering refuses a chapter when these hold an error.
/// Runs on one parse thread, as the snapshot was read.
pub fn chapter(snap: &Snapshot, shared: &Shared) -> Result<Vec<Finding>, ReadError> {
    crate::nesting::on_parse_stack(|| {
        let mut findings = snap.findings.clone();
        findings.extend(records::check(snap, &shared.ledger));
        findings.extend(prose::check(snap));
        match &shared.rules {
            Ok(declared) => findings.extend(rules::check(snap, declared)?),
            Err(finding) => findings.push(finding.clone()),
        }
        Ok(findings)
    })
}
