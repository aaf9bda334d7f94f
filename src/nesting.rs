//! How deeply source nests, and a thread whose stack holds the parsers that read it.
//!
//! syn and tera parse recursively, and syn's trees are visited and dropped recursively,
//! so a deep enough expression (hundreds of nested parentheses, a `const` of thousands of
//! `+` terms) overflows any stack, which aborts the process. So, before a Rust source is
//! parsed, [`rust_depth`] bounds how deep syn can recurse over it, from its tokens and
//! without recursing itself; a source past [`RUST_LIMIT`] is refused with a finding. The
//! prose's template expressions are bounded the same way by [`template_tokens`]. The
//! parsers then run on [`on_parse_stack`], a thread whose stack holds the limits with a
//! wide margin in a debug build (where syn's frames are largest).

use proc_macro2::{Delimiter, TokenStream, TokenTree};

/// The deepest Rust source syn may read, in [`rust_depth`]'s units. Measured in a debug
/// build, the costliest construct (a nested reference or generic type) takes about 32 KiB
/// of stack per unit; [`PARSE_STACK`] holds twice the limit at that rate.
pub const RUST_LIMIT: usize = 4000;

/// The most tokens one template expression (`{{ ... }}`, `{% ... %}`) may have.
pub const TEMPLATE_TOKENS: usize = 200;

/// The deepest nesting of template blocks (`{% if %}`, `{% for %}`, ...).
pub const TEMPLATE_BLOCKS: usize = 50;

/// The stack size of [`on_parse_stack`]'s thread: 256 MiB of address space, of which only
/// what a parse touches is ever backed by memory.
pub const PARSE_STACK: usize = 256 << 20;

/// Where a source nests deepest, when that is past the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooDeep {
    /// 1-based line of the token where the limit was passed.
    pub line: usize,
    /// The limit.
    pub limit: usize,
}

thread_local! {
    /// Whether this thread is a parse thread (so nested calls need no thread of their own).
    static PARSE_THREAD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f` on a thread with a [`PARSE_STACK`] stack and return its result; on such a
/// thread already, run it in place. A panic in `f` is resumed on the caller's thread.
pub fn on_parse_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    if PARSE_THREAD.with(std::cell::Cell::get) {
        return f();
    }
    std::thread::scope(|scope| {
        let spawned =
            std::thread::Builder::new().stack_size(PARSE_STACK).spawn_scoped(scope, || {
                PARSE_THREAD.with(|p| p.set(true));
                f()
            });
        match spawned {
            Ok(handle) => match handle.join() {
                Ok(value) => value,
                Err(panic) => std::panic::resume_unwind(panic),
            },
            // No thread to be had (resources exhausted): this is a bug-level condition.
            Err(e) => panic!("cannot start a parser thread: {e}"),
        }
    })
}

/// Check that syn can read Rust source `text` within [`RUST_LIMIT`]: `Ok` is the bound on
/// its depth, `Err` names the line where the limit is passed. Text that does not lex is
/// `Ok(0)` (the parser reports it).
///
/// The bound: every level of syn's recursion consumes at least one token of its group, or
/// enters a delimited group. So the depth at a token is at most its group's depth plus
/// the tokens before it since the last point where the recursion must have returned to
/// the group's level: after a `;`, after a `,` when no `<` or `|` came before it (generic
/// arguments and closure parameters hold commas), and before an item or statement that
/// follows a `{...}` block (an identifier other than `else` or `as`, or an attribute's
/// `#`). The bound is computed with an explicit stack, so it never recurses.
pub fn rust_depth(text: &str) -> Result<usize, TooDeep> {
    let Ok(stream) = text.parse::<TokenStream>() else { return Ok(0) };
    let result = stream_depth(stream);
    proc_macro2::extra::invalidate_current_thread_spans();
    result
}

/// [`rust_depth`] of a source already lexed (a clone of a stream is cheap), for readers
/// that lex it anyway.
pub fn stream_depth(stream: TokenStream) -> Result<usize, TooDeep> {
    token_depth(stream)
}

/// One group being walked by [`token_depth`].
struct Level {
    tokens: proc_macro2::token_stream::IntoIter,
    /// The depth of the group itself.
    base: usize,
    /// Tokens since the last point where the depth returns to `base`.
    run: usize,
    /// Whether a `<` or `|` came since then.
    open_list: bool,
    /// Whether the previous token was a `{...}` group.
    after_block: bool,
}

fn token_depth(stream: TokenStream) -> Result<usize, TooDeep> {
    let level = |stream: TokenStream, base: usize| Level {
        tokens: stream.into_iter(),
        base,
        run: 0,
        open_list: false,
        after_block: false,
    };
    let mut stack = vec![level(stream, 0)];
    let mut deepest = 0;
    while let Some(top) = stack.last_mut() {
        let Some(token) = top.tokens.next() else {
            stack.pop();
            continue;
        };
        let starts_item = top.after_block
            && match &token {
                TokenTree::Ident(i) => i != "else" && i != "as",
                TokenTree::Punct(p) => p.as_char() == '#',
                _ => false,
            };
        if starts_item {
            top.run = 0;
            top.open_list = false;
        }
        top.run += 1;
        let depth = top.base + top.run;
        deepest = deepest.max(depth);
        if depth > RUST_LIMIT {
            return Err(TooDeep { line: token.span().start().line.max(1), limit: RUST_LIMIT });
        }
        top.after_block =
            matches!(&token, TokenTree::Group(g) if g.delimiter() == Delimiter::Brace);
        match token {
            TokenTree::Punct(p) => match p.as_char() {
                ';' => {
                    top.run = 0;
                    top.open_list = false;
                }
                ',' if !top.open_list => top.run = 0,
                '<' | '|' => top.open_list = true,
                _ => {}
            },
            TokenTree::Group(g) => stack.push(level(g.stream(), depth)),
            _ => {}
        }
    }
    Ok(deepest)
}

/// Check one template expression's inner text (between its delimiters) against
/// [`TEMPLATE_TOKENS`]: its words, numbers, quoted strings and punctuation characters.
pub fn template_tokens(inner: &str) -> Result<(), usize> {
    let mut count = 0usize;
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_whitespace() {
            continue;
        }
        count += 1;
        if count > TEMPLATE_TOKENS {
            return Err(TEMPLATE_TOKENS);
        }
        if matches!(c, '"' | '\'' | '`') {
            for d in chars.by_ref() {
                if d == c {
                    break;
                }
            }
        } else if c.is_alphanumeric() || c == '_' {
            while chars.next_if(|d| d.is_alphanumeric() || matches!(d, '_' | '.')).is_some() {}
        }
    }
    Ok(())
}

/// What to tell an author whose code nests deeper than the parser reads (`limit` levels).
pub fn too_deep(limit: usize) -> String {
    format!("the code nests deeper than chapterkit's parser reads ({limit} levels): a long chain of operators or calls, or deeply nested brackets or types; split the expression with `let` bindings, named constants or type aliases, then run `cargo xtask check`")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth_ok(text: &str) -> bool {
        rust_depth(text).is_ok()
    }

    #[test]
    fn ordinary_code_is_far_below_the_limit() {
        let table: Vec<String> = (0..20_000).map(|i| format!("-{i}.5")).collect();
        let table = format!("const T: [f32; 20000] = [{}];", table.join(", "));
        assert!(depth_ok(&table));
        let items: String =
            (0..5_000).map(|i| format!("fn f{i}() {{ }}\n#[test] fn g{i}() {{}}\n")).collect();
        assert!(depth_ok(&items));
        let stmts: String =
            (0..5_000).map(|i| format!("let x{i} = {i};\nif x {{ }} else {{ }}\n")).collect();
        assert!(depth_ok(&format!("fn main() {{ {stmts} }}")));
    }

    #[test]
    fn deep_nesting_and_long_chains_are_past_it() {
        let n = RUST_LIMIT + 1;
        let parens = format!("const X: u32 = {}1{};", "(".repeat(n), ")".repeat(n));
        assert!(!depth_ok(&parens));
        let plus = format!("const X: u32 = {};", vec!["1"; n].join(" + "));
        assert!(!depth_ok(&plus));
        let generics = format!("type T = {}u8{};", "Vec<A, ".repeat(n), ">".repeat(n));
        assert!(!depth_ok(&generics));
        let closures = format!("fn f() {{ {}1 }}", "|a, b| ".repeat(n));
        assert!(!depth_ok(&closures));
        let deep = format!("fn f() {{}}\n\nconst X: u32 = {}1{};", "(".repeat(n), ")".repeat(n));
        assert_eq!(rust_depth(&deep), Err(TooDeep { line: 3, limit: RUST_LIMIT }));
    }

    #[test]
    fn unlexable_text_is_left_to_the_parser() {
        assert!(depth_ok("fn f() { ( }"));
    }

    #[test]
    fn template_tokens_count_words_strings_and_punctuation() {
        assert_eq!(template_tokens("claim(text=\"a b, c\", holds=seed0.bc.rate > 0.1)"), Ok(()));
        assert!(template_tokens(&"(".repeat(TEMPLATE_TOKENS + 1)).is_err());
        assert!(template_tokens(&vec!["1"; TEMPLATE_TOKENS].join(" + ")).is_err());
    }

    #[test]
    fn the_parse_stack_runs_the_closure_and_returns_its_value() {
        assert_eq!(on_parse_stack(|| 6 * 7), 42);
    }
}
