//! chapterkit
