//! The chapter's prose: the document and its include directives ([`document`]), the data
//! it binds ([`bindings`]), what its templates may call ([`shortcodes`], with server-side
//! [`chart`]s and [`embed`]ded files) and the [`html`] they write, the [`markers`] its passes leave, what it types ([`numbers`], against the [`quantity`]s measured) and the code it names
//! ([`coderef`]), and what is wrong with it ([`finding`]).

pub mod bindings;
pub mod chart;
pub mod coderef;
pub mod document;
pub mod embed;
pub mod finding;
pub mod html;
pub mod markers;
pub mod numbers;
pub mod quantity;
pub mod shortcodes;
pub mod taint;
