//! `#[derive(Table)]`: the field table of a contract payload, from the struct itself, so that a
//! field is written once (its declaration, with its doc comment) and everything else (the JSON
//! codec and schema, the replay comparer, the monitor's counters, the Python mirror, the header
//! checks) is derived from the table. Used by `frictiond-contract` only; see its `fields` module
//! for what the table holds.
//!
//! Per field: the name, the element type (`u8`, `u32`, `i32`, `u64`, `i64`, `f64` or a struct
//! that derives `Table` too) and the array length, whether it is per joint (an array of
//! `MAX_JOINTS`), the offset, the doc comment as one line, and the unit: the last `[...]` of the
//! doc comment that is not a link, up to its first comma (`[ns, CLOCK_MONOTONIC]` is `ns`).
//! Attributes: `#[field(counter)]` marks a `LoopStats` counter of anomalies (non-zero is worth
//! a look), `#[field(counter = "normal")]` one of normal events; `#[field(names = PATH)]`
//! names the entries of an array (a `&[&str]`).

use proc_macro::TokenStream;
use proc_macro2::TokenStream as Tokens;
use quote::quote;
use syn::{parse_macro_input, Attribute, Data, DeriveInput, Expr, Fields, LitStr, Type};

/// Derives `frictiond_contract::fields::{Fields, Described}` for a `#[repr(C)]` struct with
/// named fields.
#[proc_macro_derive(Table, attributes(field))]
pub fn derive_table(input: TokenStream) -> TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    match table(&input) {
        Ok(t) => t.into(),
        Err(e) => e.to_compile_error().into(),
    }
}

/// The doc comment as one line.
fn doc(attrs: &[Attribute]) -> String {
    let mut lines = Vec::new();
    for a in attrs {
        if let syn::Meta::NameValue(nv) = &a.meta {
            if nv.path.is_ident("doc") {
                if let Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }) = &nv.value
                {
                    let line = s.value().trim().to_string();
                    if !line.is_empty() {
                        lines.push(line);
                    }
                }
            }
        }
    }
    lines.join(" ")
}

/// The unit of a doc comment: its last `[...]` that is not a link, up to the first comma.
fn unit(doc: &str) -> String {
    let mut found = String::new();
    let mut rest = doc;
    while let Some(open) = rest.find('[') {
        let after = &rest[open + 1..];
        let Some(close) = after.find(']') else { break };
        let inside = &after[..close];
        let is_link = inside.starts_with('`') || after[close + 1..].starts_with('(');
        if !is_link && !inside.is_empty() {
            found = inside.split(',').next().unwrap_or("").trim().to_string();
        }
        rest = &after[close + 1..];
    }
    found
}

/// The `type_name` iceoryx2's `ZeroCopySend` derive is given, if any.
fn type_name(attrs: &[Attribute]) -> syn::Result<String> {
    for a in attrs {
        if a.path().is_ident("type_name") {
            return Ok(a.parse_args::<LitStr>()?.value());
        }
    }
    Ok(String::new())
}

enum Elem {
    Number(&'static str),
    Table(Box<Type>),
}

fn elem(ty: &Type) -> syn::Result<Elem> {
    if let Type::Path(p) = ty {
        if let Some(id) = p.path.get_ident() {
            for n in ["u8", "u32", "i32", "u64", "i64", "f64"] {
                if id == n {
                    return Ok(Elem::Number(n));
                }
            }
        }
        return Ok(Elem::Table(Box::new(ty.clone())));
    }
    Err(syn::Error::new_spanned(
        ty,
        "a contract field is a number, a struct deriving Table, or an array of one of them",
    ))
}

fn table(input: &DeriveInput) -> syn::Result<Tokens> {
    let name = &input.ident;
    let Data::Struct(data) = &input.data else {
        return Err(syn::Error::new_spanned(name, "Table needs a struct"));
    };
    let Fields::Named(named) = &data.fields else {
        return Err(syn::Error::new_spanned(name, "Table needs named fields"));
    };
    let root = quote!(::frictiond_contract::fields);
    let struct_doc = doc(&input.attrs);
    let tname = type_name(&input.attrs)?;
    let mut entries = Vec::new();
    let mut values = Vec::new();
    let mut values_mut = Vec::new();
    for (i, f) in named.named.iter().enumerate() {
        let Some(ident) = &f.ident else { continue };
        let fname = ident.to_string();
        let fdoc = doc(&f.attrs);
        let funit = unit(&fdoc);
        let mut counter = quote!(::core::option::Option::None);
        let mut names: Option<Expr> = None;
        for a in &f.attrs {
            if a.path().is_ident("field") {
                a.parse_nested_meta(|meta| {
                    if meta.path.is_ident("counter") {
                        let kind = if meta.input.peek(syn::Token![=]) {
                            meta.value()?.parse::<LitStr>()?.value()
                        } else {
                            "anomaly".to_string()
                        };
                        counter = match kind.as_str() {
                            "anomaly" => {
                                quote!(::core::option::Option::Some(#root::Counter::Anomaly))
                            }
                            "normal" => {
                                quote!(::core::option::Option::Some(#root::Counter::Normal))
                            }
                            _ => return Err(meta.error("counter is \"normal\" or an anomaly")),
                        };
                        Ok(())
                    } else if meta.path.is_ident("names") {
                        names = Some(meta.value()?.parse()?);
                        Ok(())
                    } else {
                        Err(meta
                            .error("expected `counter`, `counter = \"normal\"` or `names = PATH`"))
                    }
                })?;
            }
        }
        let (elem_ty, len, per_joint, array) = match &f.ty {
            Type::Array(a) => {
                let len = &a.len;
                let per_joint = matches!(len, Expr::Path(p)
                    if p.path.segments.last().is_some_and(|s| s.ident == "MAX_JOINTS"));
                (elem(&a.elem)?, quote!(#len), per_joint, true)
            }
            ty => (elem(ty)?, quote!(0), false, false),
        };
        let (elem_tokens, value, value_mut) = match &elem_ty {
            Elem::Number(n) => {
                let variant = syn::Ident::new(&n.to_uppercase(), ident.span());
                let (v, vm) = if array {
                    (quote!(&self.#ident[..]), quote!(&mut self.#ident[..]))
                } else {
                    (
                        quote!(::core::slice::from_ref(&self.#ident)),
                        quote!(::core::slice::from_mut(&mut self.#ident)),
                    )
                };
                (
                    quote!(#root::Elem::#variant),
                    quote!(#root::Value::#variant(#v)),
                    quote!(#root::ValueMut::#variant(#vm)),
                )
            }
            Elem::Table(ty) => {
                if array {
                    return Err(syn::Error::new_spanned(
                        &f.ty,
                        "arrays of structs are not supported in the contract",
                    ));
                }
                (
                    quote!(#root::Elem::Table(<#ty as #root::Described>::TABLE)),
                    quote!(#root::Value::Table(&self.#ident)),
                    quote!(#root::ValueMut::Table(&mut self.#ident)),
                )
            }
        };
        let names = match names {
            Some(e) => quote!(::core::option::Option::Some(#e)),
            None => quote!(::core::option::Option::None),
        };
        entries.push(quote! {
            #root::Field {
                name: #fname,
                elem: #elem_tokens,
                len: #len,
                per_joint: #per_joint,
                offset: ::core::mem::offset_of!(#name, #ident),
                unit: #funit,
                doc: #fdoc,
                counter: #counter,
                names: #names,
            }
        });
        values.push(quote!(#i => ::core::option::Option::Some(#value)));
        values_mut.push(quote!(#i => ::core::option::Option::Some(#value_mut)));
    }
    let sname = name.to_string();
    Ok(quote! {
        impl #root::Described for #name {
            const TABLE: &'static #root::Table = &#root::Table {
                name: #sname,
                type_name: #tname,
                doc: #struct_doc,
                size: ::core::mem::size_of::<#name>(),
                align: ::core::mem::align_of::<#name>(),
                fields: &[#(#entries),*],
            };
        }

        impl #root::Fields for #name {
            fn table(&self) -> &'static #root::Table {
                <Self as #root::Described>::TABLE
            }

            fn as_any(&self) -> &dyn ::core::any::Any {
                self
            }

            fn value(&self, i: usize) -> ::core::option::Option<#root::Value<'_>> {
                match i {
                    #(#values,)*
                    _ => ::core::option::Option::None,
                }
            }

            fn value_mut(&mut self, i: usize) -> ::core::option::Option<#root::ValueMut<'_>> {
                match i {
                    #(#values_mut,)*
                    _ => ::core::option::Option::None,
                }
            }
        }
    })
}
