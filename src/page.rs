//! The page: the built-in page's data ([`data`]), the markdown beyond CommonMark
//! ([`markup`]), the table of contents ([`toc`]), the content from one pass over the
//! prose ([`content`]), the course as one site ([`site`]), the text its search reads ([`search`]), the code colours of both
//! colour schemes ([`theme`]), rendering ([`render`]) and the course on one page ([`print`]).

pub mod content;
pub mod data;
pub mod markup;
pub mod print;
pub mod render;
pub mod search;
pub mod site;
pub mod theme;
pub mod toc;
