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
//! The elements live in one vector in document order, linked to their first
//! child and next sibling by index, and the attributes in another, so that a
//! document of any shape costs a few allocations and is dropped without
//! recursion. The tree is bounded: elements nest at most [`MAX_DEPTH`] deep
//! and a document holds at most [`MAX_NODES`] elements and attributes, so
//! that neither the stack nor the memory (under a hundred bytes a node)
//! grows with a hostile file. A `.b5r` file is six levels deep and holds a
//! few hundred nodes.

use std::borrow::Cow;

use quick_xml::Reader;
use quick_xml::errors::{Error as QxError, IllFormedError, SyntaxError};
use quick_xml::events::Event;

use crate::error::{Error, ErrorKind, Location};

/// The deepest nesting of elements accepted (the root is depth 1).
pub(crate) const MAX_DEPTH: usize = 64;

/// The most elements and attributes a document may hold, together.
pub(crate) const MAX_NODES: usize = 1_000_000;

/// No element: the end of a sibling chain. [`MAX_NODES`] keeps every index
/// below it.
const NONE: u32 = u32::MAX;

/// A parsed document, borrowing from its text `'d`.
#[derive(Debug)]
pub(crate) struct Tree<'d> {
    /// In document order; the root is the first.
    nodes: Vec<Node<'d>>,
    /// Every element's attributes, an element's in a run.
    attrs: Vec<(Cow<'d, str>, Cow<'d, str>)>,
}

#[derive(Debug)]
struct Node<'d> {
    name: Cow<'d, str>,
    /// Concatenated character data, entities resolved, not trimmed.
    text: Cow<'d, str>,
    /// Byte offset of the element's `<`.
    start: usize,
    /// Byte offset of the first character of its text (or of the element).
    text_start: usize,
    /// Its run in [`Tree::attrs`].
    attrs: (u32, u32),
    first_child: u32,
    next_sibling: u32,
}

impl<'d> Tree<'d> {
    /// The root element.
    pub fn root(&self) -> Element<'_, 'd> {
        Element { tree: self, index: 0 }
    }
}

/// One element of a [`Tree`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Element<'t, 'd> {
    tree: &'t Tree<'d>,
    index: u32,
}

impl<'t, 'd> Element<'t, 'd> {
    fn node(&self) -> &'t Node<'d> {
        &self.tree.nodes[self.index as usize]
    }

    pub fn name(&self) -> &'t str {
        &self.node().name
    }

    /// Concatenated character data, entities resolved, not trimmed.
    pub fn text(&self) -> &'t str {
        &self.node().text
    }

    /// Byte offset of the element's `<`.
    pub fn start(&self) -> usize {
        self.node().start
    }

    /// Byte offset of the first character of its text (or of the element).
    pub fn text_start(&self) -> usize {
        self.node().text_start
    }

    /// Its children in document order.
    pub fn children(&self) -> impl Iterator<Item = Element<'t, 'd>> + use<'t, 'd> {
        let tree = self.tree;
        let first = self.node().first_child;
        std::iter::successors((first != NONE).then_some(first), move |&i| {
            let next = tree.nodes[i as usize].next_sibling;
            (next != NONE).then_some(next)
        })
        .map(move |index| Element { tree, index })
    }

    /// The first child with this name.
    pub fn child(&self, name: &str) -> Option<Element<'t, 'd>> {
        self.children().find(|c| c.name() == name)
    }

    /// All children with this name.
    pub fn children_named<'a>(
        &self,
        name: &'a str,
    ) -> impl Iterator<Item = Element<'t, 'd>> + use<'a, 't, 'd> {
        self.children().filter(move |c| c.name() == name)
    }

    /// An attribute's value.
    pub fn attr(&self, name: &str) -> Option<&'t str> {
        let (from, to) = self.node().attrs;
        let attrs = &self.tree.attrs[from as usize..to as usize];
        attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_ref())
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

/// An open element and its last child so far.
struct Open {
    index: u32,
    last_child: u32,
}

/// Parses a whole document into its tree.
///
/// # Errors
/// [`ErrorKind::Empty`], [`ErrorKind::NotXml`] or [`ErrorKind::Truncated`],
/// with the line and column where the parser stopped.
pub(crate) fn parse(doc: &str) -> Result<Tree<'_>, Error> {
    parse_until(doc, |_| false)
}

/// Parses a document until `done`, asked each time one of the root's
/// children has closed, says that the tree holds what is wanted: the tree
/// of the document so far, the root still open, the rest never read (so
/// neither checked). A tree is the same whether its document goes on or
/// ends at the stop.
///
/// # Errors
/// As [`parse`], for the part of the document read.
pub(crate) fn parse_until<'d>(
    doc: &'d str,
    mut done: impl FnMut(&Tree<'d>) -> bool,
) -> Result<Tree<'d>, Error> {
    if doc.trim().is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    let mut reader = Reader::from_str(doc);
    reader.config_mut().check_end_names = true;
    // Renishaw's documents hold a few hundred elements and attributes:
    // room for them up front, not grown by doubling (an element takes four
    // bytes at least, an attribute five).
    let mut tree = Tree {
        nodes: Vec::with_capacity((doc.len() / 4).min(256)),
        attrs: Vec::with_capacity((doc.len() / 5).min(512)),
    };
    let mut open: Vec<Open> = Vec::new();
    let mut nodes = 0usize;
    // One pass over the whole document clears all its literal text and
    // values at once, unless it holds a byte that may need a closer look.
    let plain = !may_hold_disallowed(doc.as_bytes());
    loop {
        let before = position(doc, &reader);
        // quick-xml's own positions leave out a byte-order mark it skipped.
        let skipped = before as u64 - reader.buffer_position();
        let event = match reader.read_event() {
            Ok(ev) => ev,
            Err(e) => {
                let name = open.last().map(|o| tree.nodes[o.index as usize].name.as_ref());
                return Err(qx_error(doc, reader.error_position() + skipped, e, name));
            }
        };
        match event {
            Event::Start(s) => {
                let index = add_element(doc, plain, &s, before, &mut tree, &mut open, &mut nodes)?;
                open.push(Open { index, last_child: NONE });
                take_long_text(doc, plain, &mut reader, &mut tree, &open)?;
            }
            Event::Empty(s) => {
                add_element(doc, plain, &s, before, &mut tree, &mut open, &mut nodes)?;
            }
            Event::End(_) => {
                // check_end_names guarantees a matching open element.
                if open.pop().is_none() {
                    return Err(not_xml(doc, before, "an end tag without a start tag"));
                }
                if open.len() == 1 && done(&tree) {
                    return Ok(tree);
                }
            }
            Event::Text(t) => {
                let raw = t.into_inner();
                let text = if plain { raw } else { literal_text(doc, before, raw)? };
                push_text(doc, &mut tree, &open, before, text)?;
            }
            Event::CData(c) => {
                let text = c.into_inner();
                if !plain {
                    check_chars(doc, before, &text)?;
                }
                push_text(doc, &mut tree, &open, before, text)?;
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
                push_text(doc, &mut tree, &open, before, resolved)?;
            }
            Event::Eof => break,
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
        }
    }
    if let Some(o) = open.last() {
        let name = tree.nodes[o.index as usize].name.to_string();
        return Err(Error::new(ErrorKind::Truncated { element: name })
            .with_location(Location::at_byte(doc, doc.len())));
    }
    if tree.nodes.is_empty() {
        return Err(not_xml(doc, 0, "no root element"));
    }
    Ok(tree)
}

/// Where the reader stands in the document: the bytes before what is left
/// of it. (Its `buffer_position` does not count a byte-order mark it
/// skipped.)
fn position(doc: &str, reader: &Reader<&[u8]>) -> usize {
    doc.len() - reader.get_ref().len()
}

/// A text of at least this many bytes is taken by [`take_long_text`].
const LONG_TEXT: usize = 256;

/// Takes the text after a start tag, when it is long and ends at markup (no
/// reference in it), as quick-xml's `Text` event would give it, and moves
/// the reader past it: quick-xml checks the UTF-8 of every text again,
/// which for the readings is most of a document, checked whole already
/// (it is a `str`).
fn take_long_text<'d>(
    doc: &'d str,
    plain: bool,
    reader: &mut Reader<&'d [u8]>,
    tree: &mut Tree<'d>,
    open: &[Open],
) -> Result<(), Error> {
    use std::io::BufRead as _;
    let at = position(doc, reader);
    let rest = &doc.as_bytes()[at..];
    let Some(len) = memchr::memchr2(b'<', b'&', rest) else { return Ok(()) };
    if len < LONG_TEXT || rest[len] != b'<' {
        return Ok(());
    }
    // Both ends are at ASCII bytes, so on character boundaries.
    let raw = Cow::Borrowed(&doc[at..at + len]);
    let text = if plain { raw } else { literal_text(doc, at, raw)? };
    push_text(doc, tree, open, at, text)?;
    reader.stream().consume(len);
    Ok(())
}

/// Counts an element and its attributes against [`MAX_NODES`], and its
/// depth against [`MAX_DEPTH`].
fn count(doc: &str, at: usize, nodes: &mut usize, attrs: usize, depth: usize) -> Result<(), Error> {
    if depth > MAX_DEPTH {
        return Err(Error::new(ErrorKind::TooDeep { limit: MAX_DEPTH })
            .with_location(Location::at_byte(doc, at)));
    }
    *nodes += 1 + attrs;
    if *nodes > MAX_NODES {
        return Err(Error::new(ErrorKind::TooManyNodes { limit: MAX_NODES })
            .with_location(Location::at_byte(doc, at)));
    }
    Ok(())
}

/// Adds the element of a start tag as the last child of the innermost open
/// one (or as the root), and gives its index. `plain` says that the document
/// holds no byte that [`may_hold_disallowed`] flags, so only the values that
/// references made need their characters checked.
fn add_element<'d>(
    doc: &'d str,
    plain: bool,
    s: &quick_xml::events::BytesStart<'d>,
    before: usize,
    tree: &mut Tree<'d>,
    open: &mut [Open],
    nodes: &mut usize,
) -> Result<u32, Error> {
    if !tree.nodes.is_empty() && open.is_empty() {
        return Err(not_xml(doc, before, "a second root element"));
    }
    let name = lent(doc, s.name().into_inner());
    let first_attr = tree.attrs.len();
    if !(plain && plain_attributes(doc, s.attributes_raw(), &mut tree.attrs)) {
        tree.attrs.truncate(first_attr);
        quick_attributes(doc, plain, s, before, &mut tree.attrs)?;
    }
    count(doc, before, nodes, tree.attrs.len() - first_attr, open.len() + 1)?;
    // Within MAX_NODES, so every index fits.
    let index = tree.nodes.len() as u32;
    tree.nodes.push(Node {
        name,
        text: Cow::Borrowed(""),
        start: before,
        text_start: before,
        attrs: (first_attr as u32, tree.attrs.len() as u32),
        first_child: NONE,
        next_sibling: NONE,
    });
    if let Some(parent) = open.last_mut() {
        match parent.last_child {
            NONE => tree.nodes[parent.index as usize].first_child = index,
            last => tree.nodes[last as usize].next_sibling = index,
        }
        parent.last_child = index;
    }
    Ok(index)
}

/// The attributes of a start tag as quick-xml reads them: each checked
/// (quotes, duplicates), its value normalised and its references
/// resolved, pushed to `attrs`.
fn quick_attributes<'d>(
    doc: &'d str,
    plain: bool,
    s: &quick_xml::events::BytesStart<'d>,
    before: usize,
    attrs: &mut Vec<(Cow<'d, str>, Cow<'d, str>)>,
) -> Result<(), Error> {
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
    Ok(())
}

/// The most attributes of one tag [`plain_attributes`] reads.
const PLAIN_ATTRIBUTES: usize = 8;

/// The attributes `raw` (a start tag's text after its name, in `doc`) of
/// the plainest form, `name="value"` after one or more spaces, pushed to
/// `attrs` as quick-xml reads them: ASCII names, values without a
/// reference, a line end, a tab or a `<` (so that normalising leaves them
/// as they are), no name twice, at most [`PLAIN_ATTRIBUTES`]. `false` for
/// anything else, whose attributes are left to [`quick_attributes`], the
/// attributes pushed so far still in `attrs`.
fn plain_attributes<'d>(
    doc: &'d str,
    raw: &str,
    attrs: &mut Vec<(Cow<'d, str>, Cow<'d, str>)>,
) -> bool {
    let first = attrs.len();
    let Some(at) = (raw.as_ptr() as usize).checked_sub(doc.as_ptr() as usize) else {
        return false;
    };
    let Some(raw) = doc.get(at..at.saturating_add(raw.len())) else {
        return false;
    };
    let b = raw.as_bytes();
    let is_space = |c: u8| matches!(c, b' ' | b'\t' | b'\n' | b'\r');
    let is_name = |c: u8| c.is_ascii_alphanumeric() || matches!(c, b'_' | b':' | b'-' | b'.');
    let mut i = 0;
    loop {
        let spaced = i;
        while b.get(i).copied().is_some_and(is_space) {
            i += 1;
        }
        if i == b.len() {
            return true;
        }
        let key = i;
        while b.get(i).copied().is_some_and(is_name) {
            i += 1;
        }
        // A name starts with a letter, '_' or ':', after a space.
        let starts = b[key].is_ascii_alphabetic() || matches!(b[key], b'_' | b':');
        if i == spaced || !starts || b.get(i) != Some(&b'=') || b.get(i + 1) != Some(&b'"') {
            return false;
        }
        let value = i + 2;
        let Some(len) = b[value..].iter().position(|&c| c == b'"') else {
            return false;
        };
        let v = &b[value..value + len];
        if v.iter().any(|&c| matches!(c, b'&' | b'<' | b'\t' | b'\n' | b'\r')) {
            return false;
        }
        // (Every end is at an ASCII byte, so on a character boundary.)
        let (k, v) = (&raw[key..i], &raw[value..value + len]);
        // (A tag of many attributes is left to quick-xml, whose check for
        // a name twice does not grow with the square of their number.)
        if attrs.len() - first >= PLAIN_ATTRIBUTES
            || attrs[first..].iter().any(|(seen, _)| seen == k)
        {
            return false;
        }
        attrs.push((Cow::Borrowed(k), Cow::Borrowed(v)));
        i = value + len + 1;
    }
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
/// character from U+F000 on (the lead byte 0xEF of U+FFFE and U+FFFF). The
/// blocks are folded without branches, which the compiler vectorises; the
/// exact check runs only on the rare text flagged here.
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

/// Appends a piece of checked text to the open element. The first piece is
/// kept as it comes (borrowed when it is the document's); a second one makes
/// the text an owned concatenation.
fn push_text<'d>(
    doc: &'d str,
    tree: &mut Tree<'d>,
    open: &[Open],
    at: usize,
    text: Cow<'d, str>,
) -> Result<(), Error> {
    match open.last() {
        Some(o) => {
            let el = &mut tree.nodes[o.index as usize];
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

#[cfg(test)]
mod tests {
    use super::*;

    #[track_caller]
    fn message(doc: &str) -> String {
        parse(doc).expect_err("refused").to_string()
    }

    #[test]
    fn characters_outside_xml_are_refused_where_their_text_or_tag_starts() {
        let refused = |at: &str, ch: &str| {
            format!("not well-formed XML: character {ch} is not allowed in XML ({at})")
        };
        let cases = [
            ("<A>\n  <B>O\u{1}p</B>\n</A>", "line 2, column 6", "U+0001"),
            ("<A>\n  <B a=\"x\u{1}y\"/>\n</A>", "line 2, column 3", "U+0001"),
            ("<A>\n  <B a=\"x&#1;y\"/>\n</A>", "line 2, column 3", "U+0001"),
            ("<A>\n  <B><![CDATA[a\u{2}b]]></B>\n</A>", "line 2, column 6", "U+0002"),
            ("<A>\n  <B>a&#xFFFE;b</B>\n</A>", "line 2, column 7", "U+FFFE"),
            ("<A>\n  <B>a\u{ffff}b</B>\n</A>", "line 2, column 6", "U+FFFF"),
            ("<A>\r\n  <B>ab</B>\r\n  <C>c\u{1b}d</C>\r\n</A>", "line 3, column 6", "U+001B"),
            ("<A>\n  <B>a\u{f000}b</B>\n  <C>c\u{0}</C>\n</A>", "line 3, column 6", "U+0000"),
        ];
        for (doc, at, ch) in cases {
            assert_eq!(message(doc), refused(at, ch), "{doc:?}");
        }
    }

    #[test]
    fn a_long_text_is_kept_as_a_short_one() {
        // Past LONG_TEXT bytes the text is taken by take_long_text, below it
        // by quick-xml's Text event: the same text, start and errors.
        for reps in [3, 100] {
            let body = "-0.00119 ".repeat(reps);
            let doc = format!(
                "<A>\n  <R>{body}</R>\n  <S>{body}\r\n{body}</S>\n  <T>{body}&amp;</T>\n</A>"
            );
            let tree = parse(&doc).unwrap();
            let [r, s, t] = ["R", "S", "T"].map(|n| tree.root().child(n).unwrap());
            assert_eq!((r.text(), r.text_start()), (&body[..], doc.find(&body).unwrap()));
            assert_eq!(s.text(), format!("{body}\n{body}"), "line ends normalised");
            assert_eq!(t.text(), format!("{body}&"), "a reference keeps the text whole");
            assert_eq!(tree.root().text(), "\n  \n  \n  \n");
            let bad = doc.replacen("<S>-0.00119", "<S>-0.0\u{1}119", 1);
            let want =
                "not well-formed XML: character U+0001 is not allowed in XML (line 3, column 6)";
            assert_eq!(message(&bad), want, "{reps}");
            // After a byte-order mark, which quick-xml skips without
            // counting it, and with a character of more than one byte
            // before the text.
            for tag in ["R", "READINGS"] {
                let doc = format!("\u{feff}<A u=\"é\"><{tag}>{body}</{tag}></A>");
                let tree = parse(&doc).unwrap();
                let r = tree.root().child(tag).unwrap();
                assert_eq!((r.text(), r.text_start()), (&body[..], doc.find(&body).unwrap()));
            }
            // A long text the document ends in: refused as a short one is.
            let what = |m: String| m.split(" (line").next().unwrap_or_default().to_string();
            assert_eq!(what(message(&format!("<A>\n<R>{body}"))), what(message("<A>\n<R>1")));
        }
        // quick-xml's errors after a byte-order mark, at the document's
        // place.
        let mismatched = "<A>\n  <B></C>\n</A>";
        assert_eq!(message(&format!("\u{feff}{mismatched}")), message(mismatched));
        // Exactly LONG_TEXT bytes.
        let body = "x".repeat(LONG_TEXT);
        assert_eq!(parse(&format!("<A>{body}</A>")).unwrap().root().text(), body);
    }

    #[test]
    fn text_and_values_are_kept_as_xml_gives_them() {
        let doc = "<A k=\"v\" t=\"a\tb&#10;c\">\r\n<B>x&amp;y</B><C><![CDATA[p\r\nq]]></C>\
                   <D>\u{f000}\u{feff}\u{fffd}\t</D><B>2</B><E>-0.1 0.2</E></A>";
        let tree = parse(doc).unwrap();
        let a = tree.root();
        assert_eq!((a.name(), a.attr("k"), a.attr("t")), ("A", Some("v"), Some("a b\nc")));
        assert_eq!(a.attr("x"), None);
        // Line ends of literal text are normalised, those of CDATA are not.
        assert_eq!(a.text(), "\n");
        let names: Vec<&str> = a.children().map(|c| c.name()).collect();
        assert_eq!(names, ["B", "C", "D", "B", "E"]);
        let b: Vec<&str> = a.children_named("B").map(|c| c.text()).collect();
        assert_eq!(b, ["x&y", "2"]);
        assert_eq!(a.child("C").unwrap().text(), "p\r\nq");
        assert_eq!(a.child("D").unwrap().text(), "\u{f000}\u{feff}\u{fffd}\t");
        let e = a.child("E").unwrap();
        assert_eq!(
            (e.start(), e.text_start()),
            (doc.find("<E>").unwrap(), doc.find("-0.1").unwrap())
        );
        // One piece of literal text is the document's own bytes.
        assert_eq!(e.text().as_ptr(), doc[e.text_start()..].as_ptr());
        assert!(a.child("F").is_none());
    }

    /// A start tag's attributes, near the plain form: names with a byte
    /// now and then that does not belong, spaces or none, quotes of either
    /// kind, values with references, line ends and tabs, a name twice.
    fn tag() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        let name =
            prop::sample::select(vec!["A", "NAME", "DT", "x:y", "_a.b-c", "1a", "-a", "é", "A"]);
        let eq = prop::sample::select(vec!["=", "=", "=", " = ", ""]);
        let quote = prop::sample::select(vec!["\"", "\"", "\"", "'"]);
        let value = "[a-z0-9 .<&;\t\n\r-]{0,6}";
        let space = prop::sample::select(vec![" ", " ", "  ", "\n ", "\t", ""]);
        let attr = (space, name, eq, quote, value)
            .prop_map(|(s, n, e, q, v)| format!("{s}{n}{e}{q}{v}{q}"));
        let end = prop::sample::select(vec![">", "/>", " >", " />"]);
        (prop::collection::vec(attr, 0..4), end).prop_map(|(attrs, end)| {
            format!("<E{}{end}</E>", attrs.concat()).replace("/></E>", "/>")
        })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(3000))]

        #[test]
        fn plain_attributes_are_those_quick_xml_reads(doc in tag()) {
            // Where the plain reader takes a tag's attributes, they are
            // quick-xml's, and the tree is the same as without it.
            let mut reader = Reader::from_str(&doc);
            let Ok(Event::Start(s) | Event::Empty(s)) = reader.read_event() else {
                return Ok(());
            };
            let (mut plain, mut quick) = (Vec::new(), Vec::new());
            let quick_ok = quick_attributes(&doc, true, &s, 0, &mut quick).is_ok();
            if plain_attributes(&doc, s.attributes_raw(), &mut plain) {
                proptest::prop_assert!(quick_ok, "{:?}", doc);
                proptest::prop_assert_eq!(&plain, &quick, "{:?}", doc);
            }
        }
    }
}
