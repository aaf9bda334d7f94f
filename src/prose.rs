//! The chapter's prose: the document and its include directives ([`document`]), the data
//! it binds ([`bindings`]), what its templates may call ([`shortcodes`]), and the checks
//! of what it says: numbers typed by hand ([`numbers`]) and code it names ([`coderef`]).

pub mod bindings;
pub mod coderef;
pub mod document;
pub mod numbers;
pub mod shortcodes;
