//! The XML parsing core: a small element tree over quick-xml, with byte
//! offsets kept so that every later error can say where it is.
//!
//! The tree is built in one pass and holds no I/O. Entities are resolved
//! (the five predefined ones and character references); comments,
//! processing instructions and the declaration are skipped. Names, values
//! and text borrow from the document wherever they are its bytes unchanged
//! (one piece of literal text, a value without references), so a large
//! `READINGS` element is never copied.
//!
//! The tree is bounded: elements nest at most [`MAX_DEPTH`] deep and a
//! document holds at most [`MAX_NODES`] elements and attributes, so that
//! neither the stack (recursive walks, the drop) nor the memory (about a
//! hundred bytes a node) grows with a hostile file. A `.b5r` file is six
//! levels deep and holds a few hundred nodes.

use std::borrow::Cow;

use quick_xml::Reader;
use quick_xml::errors::{Error as QxError, IllFormedError, SyntaxError};
use quick_xml::events::Event;

use crate::error::{Error, ErrorKind, Location};

/// The deepest nesting of elements accepted (the root is depth 1).
pub(crate) const MAX_DEPTH: usize = 64;

/// The most elements and attributes a document may hold, together.
pub(crate) const MAX_NODES: usize = 1_000_000;

/// One element of the tree, borrowing from the document `'d`.
#[derive(Debug, Clone)]
pub(crate) struct Element<'d> {
    pub name: Cow<'d, str>,
    pub attrs: Vec<(Cow<'d, str>, Cow<'d, str>)>,
    pub children: Vec<Element<'d>>,
    /// Concatenated character data, entities resolved, not trimmed.
    pub text: Cow<'d, str>,
    /// Byte offset of the element's `<`.
    pub start: usize,
    /// Byte offset of the first character of its text (or of the element).
    pub text_start: usize,
}

impl<'d> Element<'d> {
    fn new(
        name: Cow<'d, str>,
        attrs: Vec<(Cow<'d, str>, Cow<'d, str>)>,
        start: usize,
    ) -> Element<'d> {
        Element {
            name,
            attrs,
            children: Vec::new(),
            text: Cow::Borrowed(""),
            start,
            text_start: start,
        }
    }

    /// The first child with this name.
    pub fn child(&self, name: &str) -> Option<&Element<'d>> {
        self.children.iter().find(|c| c.name == name)
    }

    /// All children with this name.
    pub fn children_named<'a>(
        &'a self,
        name: &'a str,
    ) -> impl Iterator<Item = &'a Element<'d>> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// An attribute's value.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_ref())
    }
}

impl Drop for Element<'_> {
    /// Children are dropped from a work list, not by recursion, so the
    /// stack does not depend on the depth.
    fn drop(&mut self) {
        let mut pending = std::mem::take(&mut self.children);
        while let Some(mut el) = pending.pop() {
            pending.append(&mut el.children);
        }
    }
}

fn qx_error(doc: &str, pos: u64, e: QxError, open: Option<&str>) -> Error {
    let loc = Location::at_byte(doc, pos as usize);
    let kind = match &e {
        QxError::Syntax(
            SyntaxError::UnclosedTag
            | SyntaxError::UnclosedCData
            | SyntaxError::UnclosedComment
            | SyntaxError::UnclosedPI
            | SyntaxError::UnclosedXmlDecl
            | SyntaxError::UnclosedDoctype
            | SyntaxError::UnclosedSingleQuotedAttributeValue
            | SyntaxError::UnclosedDoubleQuotedAttributeValue,
        )
        | QxError::IllFormed(IllFormedError::UnclosedReference)
            if !doc.as_bytes().get(pos as usize..).is_some_and(|rest| rest.contains(&b'>')) =>
        {
            ErrorKind::Truncated { element: open.unwrap_or("TEST_DOCUMENT").to_string() }
        }
        QxError::IllFormed(IllFormedError::MissingEndTag(name)) => {
            ErrorKind::Truncated { element: name.clone() }
        }
        _ => ErrorKind::NotXml { message: e.to_string() },
    };
    Error::new(kind).with_location(loc)
}

fn not_xml(doc: &str, pos: usize, message: &str) -> Error {
    Error::new(ErrorKind::NotXml { message: message.to_string() })
        .with_location(Location::at_byte(doc, pos))
}

/// Parses a whole document into its root element.
///
/// # Errors
/// [`ErrorKind::Empty`], [`ErrorKind::NotXml`] or [`ErrorKind::Truncated`],
/// with the line and column where the parser stopped.
pub(crate) fn parse(doc: &str) -> Result<Element<'_>, Error> {
    if doc.trim().is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    let mut reader = Reader::from_str(doc);
    reader.config_mut().check_end_names = true;
    let mut stack: Vec<Element<'_>> = Vec::new();
    let mut root: Option<Element<'_>> = None;
    let mut nodes = 0usize;
    // One pass over the whole document clears all its literal text and
    // values at once, unless it holds a byte that may need a closer look.
    let plain = !may_hold_disallowed(doc.as_bytes());
    loop {
        let before = reader.buffer_position() as usize;
        let event = match reader.read_event() {
            Ok(ev) => ev,
            Err(e) => {
                let open = stack.last().map(|el| el.name.as_ref());
                return Err(qx_error(doc, reader.error_position(), e, open));
            }
        };
        match event {
            Event::Start(s) => {
                let el = element_from(doc, plain, &s, before, &stack, &root)?;
                count(doc, before, &mut nodes, &el, stack.len() + 1)?;
                stack.push(el);
            }
            Event::Empty(s) => {
                let el = element_from(doc, plain, &s, before, &stack, &root)?;
                count(doc, before, &mut nodes, &el, stack.len() + 1)?;
                attach(&mut stack, &mut root, el);
            }
            Event::End(_) => {
                // check_end_names guarantees a matching open element.
                let Some(el) = stack.pop() else {
                    return Err(not_xml(doc, before, "an end tag without a start tag"));
                };
                attach(&mut stack, &mut root, el);
            }
            Event::Text(t) => {
                let raw = t.into_inner();
                let text = if plain { raw } else { literal_text(doc, before, raw)? };
                push_text(doc, &mut stack, before, text)?;
            }
            Event::CData(c) => {
                let text = c.into_inner();
                if !plain {
                    check_chars(doc, before, &text)?;
                }
                push_text(doc, &mut stack, before, text)?;
            }
            Event::GeneralRef(r) => {
                let resolved: Cow<'_, str> = match r.resolve_char_ref() {
                    Ok(Some(ch)) => Cow::Owned(ch.to_string()),
                    Ok(None) => match quick_xml::escape::resolve_predefined_entity(&r) {
                        Some(s) => Cow::Borrowed(s),
                        None => {
                            return Err(not_xml(doc, before, &format!("unknown entity &{};", &*r)));
                        }
                    },
                    Err(e) => return Err(not_xml(doc, before, &e.to_string())),
                };
                check_chars(doc, before, &resolved)?;
                push_text(doc, &mut stack, before, resolved)?;
            }
            Event::Eof => break,
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(Error::new(ErrorKind::Truncated { element: open.name.to_string() })
            .with_location(Location::at_byte(doc, doc.len())));
    }
    root.ok_or_else(|| not_xml(doc, 0, "no root element"))
}

/// Counts an element and its attributes against [`MAX_NODES`], and its
/// depth against [`MAX_DEPTH`].
fn count(doc: &str, at: usize, nodes: &mut usize, el: &Element, depth: usize) -> Result<(), Error> {
    if depth > MAX_DEPTH {
        return Err(Error::new(ErrorKind::TooDeep { limit: MAX_DEPTH })
            .with_location(Location::at_byte(doc, at)));
    }
    *nodes += 1 + el.attrs.len();
    if *nodes > MAX_NODES {
        return Err(Error::new(ErrorKind::TooManyNodes { limit: MAX_NODES })
            .with_location(Location::at_byte(doc, at)));
    }
    Ok(())
}

/// An element from its start tag; `plain` says that the document holds no
/// byte that [`may_hold_disallowed`] flags, so only the values that
/// references made need their characters checked.
fn element_from<'d>(
    doc: &'d str,
    plain: bool,
    s: &quick_xml::events::BytesStart<'d>,
    before: usize,
    stack: &[Element<'d>],
    root: &Option<Element<'d>>,
) -> Result<Element<'d>, Error> {
    if root.is_some() && stack.is_empty() {
        return Err(not_xml(doc, before, "a second root element"));
    }
    let name = lent(doc, s.name().into_inner());
    let mut attrs = Vec::new();
    for a in s.attributes() {
        let a = a.map_err(|e| not_xml(doc, before, &e.to_string()))?;
        let value = a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map_err(|e| not_xml(doc, before, &e.to_string()))?;
        let value = match value {
            Cow::Borrowed(v) => {
                if !plain {
                    check_chars(doc, before, v)?;
                }
                lent(doc, v)
            }
            Cow::Owned(v) => {
                check_chars(doc, before, &v)?;
                Cow::Owned(v)
            }
        };
        attrs.push((lent(doc, a.key.into_inner()), value));
    }
    Ok(Element::new(name, attrs, before))
}

/// `part` with the document's lifetime. The reader lends its events pieces
/// of the document, but only for as long as the event lives; a piece is
/// found again in the document by its address, so that it is not copied. A
/// piece that is not in the document is copied.
fn lent<'d>(doc: &'d str, part: &str) -> Cow<'d, str> {
    let in_doc = (part.as_ptr() as usize)
        .checked_sub(doc.as_ptr() as usize)
        .and_then(|start| doc.get(start..start.checked_add(part.len())?));
    match in_doc {
        // The same address and length within one string: the same bytes.
        Some(p) => Cow::Borrowed(p),
        None => Cow::Owned(part.to_string()),
    }
}

/// XML 1.0 `Char`: tab, LF, CR, and everything from U+0020 except U+FFFE/FFFF.
pub(crate) fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r') || (c >= ' ' && c != '\u{fffe}' && c != '\u{ffff}')
}

/// Literal text with its line ends normalised and its characters checked.
///
/// XML 1.0 end-of-line handling (CR LF and a lone CR become LF) applies to
/// literal text only, not to characters given by reference (`&#13;`). Both
/// the line ends and a character to refuse need a byte that
/// [`may_hold_disallowed`] flags, so one pass clears almost all text.
fn literal_text<'d>(doc: &str, at: usize, raw: Cow<'d, str>) -> Result<Cow<'d, str>, Error> {
    if !may_hold_disallowed(raw.as_bytes()) {
        return Ok(raw);
    }
    let text = if raw.contains('\r') {
        Cow::Owned(raw.replace("\r\n", "\n").replace('\r', "\n"))
    } else {
        raw
    };
    refuse_disallowed(doc, at, &text)?;
    Ok(text)
}

/// Refuses text with a character outside XML's `Char`, naming the first one;
/// `at` is where the text's event starts. quick-xml does not check this.
fn check_chars(doc: &str, at: usize, text: &str) -> Result<(), Error> {
    if may_hold_disallowed(text.as_bytes()) { refuse_disallowed(doc, at, text) } else { Ok(()) }
}

/// The exact check behind [`check_chars`].
fn refuse_disallowed(doc: &str, at: usize, text: &str) -> Result<(), Error> {
    match text.chars().find(|&c| !is_xml_char(c)) {
        None => Ok(()),
        Some(c) => {
            Err(not_xml(doc, at, &format!("character U+{:04X} is not allowed in XML", c as u32)))
        }
    }
}

/// Whether the bytes may hold a character outside XML's `Char` or a line end
/// to normalise: a control below U+0020 other than tab and LF, or a
/// character from U+F000 on (the lead byte 0xEF of U+FFFE and U+FFFF). The blocks are folded without
/// branches, which the compiler vectorises; the exact check of
/// [`check_chars`] runs only on the rare text flagged here.
fn may_hold_disallowed(bytes: &[u8]) -> bool {
    let flagged = |b: u8| u8::from(((b < 0x20) & (b != b'\t') & (b != b'\n')) | (b == 0xEF));
    let fold = |block: &[u8]| block.iter().fold(0, |seen, &b| seen | flagged(b)) != 0;
    let mut blocks = bytes.chunks_exact(64);
    if blocks.by_ref().any(fold) {
        return true;
    }
    // The short rest is padded with spaces to a whole block, so that it too
    // is folded as vectors (most texts and values are shorter than a block).
    let rest = blocks.remainder();
    let mut last = [b' '; 64];
    last[..rest.len()].copy_from_slice(rest);
    fold(&last)
}

fn attach<'d>(stack: &mut [Element<'d>], root: &mut Option<Element<'d>>, el: Element<'d>) {
    match stack.last_mut() {
        Some(parent) => parent.children.push(el),
        None => *root = Some(el),
    }
}

/// Appends a piece of checked text to the open element. The first piece is
/// kept as it comes (borrowed when it is the document's); a second one makes
/// the text an owned concatenation.
fn push_text<'d>(
    doc: &'d str,
    stack: &mut [Element<'d>],
    at: usize,
    text: Cow<'d, str>,
) -> Result<(), Error> {
    match stack.last_mut() {
        Some(el) => {
            if el.text.is_empty() {
                el.text_start = at;
                el.text = text;
            } else {
                el.text.to_mut().push_str(&text);
            }
            Ok(())
        }
        None if text.trim().is_empty() => Ok(()),
        None => Err(not_xml(doc, at, "text outside the root element")),
    }
}
