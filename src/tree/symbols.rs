//! The names a Rust source defines: functions, types, fields, constants (with their
//! values), clap flags (with their defaults), imports and bindings, each with its line,
//! so the prose's inline code can be checked against the code it names.
//!
//! Entry points: [`symbols`] (a whole file) and [`of_region`] (a region's text, which may
//! be items or the statements of a function body). Rust is parsed on
//! [`nesting::on_parse_stack`], after [`nesting::stream_depth`] has bounded how deep it
//! nests.

use syn::spanned::Spanned;
use syn::visit::Visit;

use crate::located::LineError;
use crate::nesting;

/// What kind of thing a [`Symbol`] names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SymbolKind {
    /// A free function (`fn name`).
    Fn,
    /// A function inside an `impl` or `trait` block; `parent` is the type or trait.
    Method,
    /// A struct.
    Struct,
    /// A named struct field; `parent` is the struct.
    Field,
    /// An enum.
    Enum,
    /// An enum variant; `parent` is the enum.
    Variant,
    /// A `const` item.
    Const,
    /// A `static` item.
    Static,
    /// A `type` alias.
    TypeAlias,
    /// A trait.
    Trait,
    /// A `macro_rules!` macro.
    Macro,
    /// A `mod` item.
    Module,
    /// A clap command-line flag: a field with `#[arg(long)]`; `name` is `--the-flag`,
    /// `parent` the struct, and `default` the default value's source text, if any.
    Flag,
    /// A name brought into scope by `use` (the last segment, or the `as` rename).
    Import,
    /// A binding: a `let`, a function parameter, a closure or its parameter.
    Local,
}

/// A name a Rust region defines.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Symbol {
    /// What the name is.
    pub kind: SymbolKind,
    /// The name as written (for [`SymbolKind::Flag`], `--long-name`).
    pub name: String,
    /// The enclosing struct, enum, impl type or trait, if any.
    pub parent: Option<String>,
    /// 1-based line in the file where the name appears.
    pub line: usize,
    /// For flags, the default value's source text (`default_value_t = 8` gives `8`); for
    /// constants, their value's.
    pub default: Option<String>,
}

/// The symbols of a Rust region's text, whose first line is line `base` of its file: the
/// text must be whole items or whole statements. An error is the parser's message at the
/// file's line, from whichever reading got further into the text.
pub fn of_region(text: &str, base: usize) -> Result<Vec<Symbol>, LineError> {
    let mut indexer = Indexer { base, parents: Vec::new(), symbols: Vec::new() };
    match syn::parse_file(text) {
        Ok(file) => indexer.visit_file(&file),
        Err(item_err) => {
            use syn::parse::Parser;
            match syn::Block::parse_within.parse_str(text) {
                Ok(stmts) => stmts.iter().for_each(|s| indexer.visit_stmt(s)),
                Err(stmt_err) => {
                    let item_line = item_err.span().start().line;
                    let stmt_line = stmt_err.span().start().line;
                    let (err, line) = if stmt_line > item_line {
                        (stmt_err, stmt_line)
                    } else {
                        (item_err, item_line)
                    };
                    return Err(LineError::at(base + line.max(1) - 1, err.to_string()));
                }
            }
        }
    }
    Ok(indexer.symbols)
}

/// Every symbol a whole Rust source file defines, imports or binds, with the file's
/// lines. An error is the parser's message and its 1-based line.
pub fn symbols(text: &str) -> Result<Vec<Symbol>, LineError> {
    // As `syn::parse_file` reads a file, but lexed once for the depth check and the parse.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let text = match text.strip_prefix("#!") {
        Some(rest) if !rest.trim_start().starts_with('[') => {
            &text[text.find('\n').unwrap_or(text.len())..]
        }
        _ => text,
    };
    let error = |e: syn::Error| LineError::at(e.span().start().line.max(1), e.to_string());
    nesting::on_parse_stack(|| {
        let stream: proc_macro2::TokenStream =
            text.parse().map_err(|e: proc_macro2::LexError| error(e.into()))?;
        nesting::stream_depth(stream.clone())
            .map_err(|deep| LineError::at(deep.line, nesting::too_deep(deep.limit)))?;
        let file: syn::File = syn::parse2(stream).map_err(error)?;
        let mut indexer = Indexer { base: 1, parents: Vec::new(), symbols: Vec::new() };
        indexer.visit_file(&file);
        Ok(indexer.symbols)
    })
}

/// Collects the symbols of a parsed region.
struct Indexer {
    /// File line of the region's first text line.
    base: usize,
    /// Enclosing struct / enum / impl / trait names.
    parents: Vec<String>,
    symbols: Vec<Symbol>,
}

impl Indexer {
    fn push(&mut self, kind: SymbolKind, ident: &syn::Ident) {
        let line = self.line(ident.span());
        self.symbols.push(Symbol {
            kind,
            name: ident.to_string(),
            parent: self.parents.last().cloned(),
            line,
            default: None,
        });
    }

    fn line(&self, span: proc_macro2::Span) -> usize {
        self.base + span.start().line.max(1) - 1
    }

    /// Record a clap flag if the field carries `#[arg(long ...)]` (or `#[clap(long ...)]`).
    fn flag(&mut self, field: &syn::Field, ident: &syn::Ident) {
        for attr in &field.attrs {
            if !(attr.path().is_ident("arg") || attr.path().is_ident("clap")) {
                continue;
            }
            let mut long: Option<String> = None;
            let mut default: Option<String> = None;
            let parsed = attr.parse_nested_meta(|meta| {
                if meta.path.is_ident("long") {
                    long = Some(if meta.input.peek(syn::Token![=]) {
                        let lit: syn::LitStr = meta.value()?.parse()?;
                        lit.value()
                    } else {
                        ident.to_string().trim_start_matches("r#").replace('_', "-")
                    });
                } else if meta.path.is_ident("default_value_t")
                    || meta.path.is_ident("default_value")
                {
                    if meta.input.peek(syn::Token![=]) {
                        let expr: syn::Expr = meta.value()?.parse()?;
                        default = Some(match &expr {
                            syn::Expr::Lit(syn::ExprLit { lit: syn::Lit::Str(s), .. }) => s.value(),
                            _ => expr.span().source_text().unwrap_or_else(|| "?".to_string()),
                        });
                    }
                } else if meta.input.peek(syn::Token![=]) {
                    // Any other `key = value`: skip the value.
                    let _: syn::Expr = meta.value()?.parse()?;
                } else if meta.input.peek(syn::token::Paren) {
                    let _group: proc_macro2::Group = meta.input.parse()?;
                }
                Ok(())
            });
            if parsed.is_ok() {
                if let Some(long) = long {
                    let line = self.line(ident.span());
                    self.symbols.push(Symbol {
                        kind: SymbolKind::Flag,
                        name: format!("--{long}"),
                        parent: self.parents.last().cloned(),
                        line,
                        default,
                    });
                }
            }
        }
    }
}

impl<'ast> Visit<'ast> for Indexer {
    fn visit_item_fn(&mut self, node: &'ast syn::ItemFn) {
        self.push(SymbolKind::Fn, &node.sig.ident);
        syn::visit::visit_item_fn(self, node);
    }

    fn visit_impl_item_fn(&mut self, node: &'ast syn::ImplItemFn) {
        self.push(SymbolKind::Method, &node.sig.ident);
        syn::visit::visit_impl_item_fn(self, node);
    }

    fn visit_trait_item_fn(&mut self, node: &'ast syn::TraitItemFn) {
        self.push(SymbolKind::Method, &node.sig.ident);
        syn::visit::visit_trait_item_fn(self, node);
    }

    fn visit_item_struct(&mut self, node: &'ast syn::ItemStruct) {
        self.push(SymbolKind::Struct, &node.ident);
        self.parents.push(node.ident.to_string());
        for field in &node.fields {
            if let Some(ident) = &field.ident {
                self.push(SymbolKind::Field, ident);
                self.flag(field, ident);
            }
        }
        self.parents.pop();
    }

    fn visit_item_enum(&mut self, node: &'ast syn::ItemEnum) {
        self.push(SymbolKind::Enum, &node.ident);
        self.parents.push(node.ident.to_string());
        for variant in &node.variants {
            self.push(SymbolKind::Variant, &variant.ident);
        }
        self.parents.pop();
    }

    fn visit_item_const(&mut self, node: &'ast syn::ItemConst) {
        self.push(SymbolKind::Const, &node.ident);
        // A constant's value, so a flag whose default names it can be checked.
        if let Some(symbol) = self.symbols.last_mut() {
            symbol.default = node.expr.span().source_text();
        }
        syn::visit::visit_item_const(self, node);
    }

    fn visit_impl_item_const(&mut self, node: &'ast syn::ImplItemConst) {
        self.push(SymbolKind::Const, &node.ident);
    }

    fn visit_item_static(&mut self, node: &'ast syn::ItemStatic) {
        self.push(SymbolKind::Static, &node.ident);
    }

    fn visit_item_type(&mut self, node: &'ast syn::ItemType) {
        self.push(SymbolKind::TypeAlias, &node.ident);
    }

    fn visit_item_trait(&mut self, node: &'ast syn::ItemTrait) {
        self.push(SymbolKind::Trait, &node.ident);
        self.parents.push(node.ident.to_string());
        syn::visit::visit_item_trait(self, node);
        self.parents.pop();
    }

    fn visit_item_impl(&mut self, node: &'ast syn::ItemImpl) {
        let name = match &*node.self_ty {
            syn::Type::Path(p) => p.path.segments.last().map(|s| s.ident.to_string()),
            _ => None,
        };
        self.parents.push(name.unwrap_or_default());
        syn::visit::visit_item_impl(self, node);
        self.parents.pop();
    }

    fn visit_item_macro(&mut self, node: &'ast syn::ItemMacro) {
        if let Some(ident) = &node.ident {
            self.push(SymbolKind::Macro, ident);
        }
    }

    fn visit_item_mod(&mut self, node: &'ast syn::ItemMod) {
        self.push(SymbolKind::Module, &node.ident);
        syn::visit::visit_item_mod(self, node);
    }

    fn visit_use_name(&mut self, node: &'ast syn::UseName) {
        self.push(SymbolKind::Import, &node.ident);
    }

    fn visit_use_rename(&mut self, node: &'ast syn::UseRename) {
        self.push(SymbolKind::Import, &node.rename);
    }

    fn visit_pat_ident(&mut self, node: &'ast syn::PatIdent) {
        self.push(SymbolKind::Local, &node.ident);
        syn::visit::visit_pat_ident(self, node);
    }
}
