//! The page: the built-in page's data ([`model`]), the markdown beyond CommonMark
//! ([`markup`]), server-side charts ([`chart`]), the table of contents ([`toc`]), the
//! files a page embeds ([`embed`]), the course as one site ([`site`]), rendering
//! ([`render`]) and the authoring loop ([`serve`]).

pub mod chart;
pub mod embed;
pub mod markup;
pub mod model;
pub mod render;
pub mod serve;
pub mod site;
pub mod toc;
