#!/usr/bin/python3
"""docs/errors.md lists only messages that a test checks and that gala's source can print.

Usage: errors_doc_test.py --root REPO [--doc docs/errors.md] [--cli11-include DIR] [-v]

What is read from the document
  Every Markdown table whose header row has a "message" column. In each body row the
  message cell holds exactly one code span (`text`, or ``text`` when the text holds a
  backtick) and nothing else, or a lone "—" when the tests check only the exit code or
  the location. A message cell may end with the marker "(CLI11)": the text is composed by
  the command-line parser CLI11, not by gala (see below). Inside a table, a "|" in the
  message is written "\\|"; it is un-escaped before matching. Code spans in the "where"
  and "check" columns (field names, check ids, paths) must occur in a test file too
  (check 1 below; they are not looked up in the source).

Placeholders
  A message is literal text with placeholders for the parts that vary: "<name>" (a
  letter, then letters, digits, "_", ".", "-"; e.g. <path>, <n>, <key>) or "…" (any
  text the tests do not pin down). Splitting a message at its placeholders gives its
  literal fragments.

Check 1 (a test checks it): the message occurs in the string literals of one test file
  (tests/**/*.cpp, tests/**/*.py). Each file's literals are extracted and un-escaped
  (C++: escapes, raw strings, adjacent literals joined; Python: escapes, raw/f-strings,
  adjacent literals joined); literals that are not adjacent are joined with a NUL, which
  stands for the expression between them (`"line " + n + ": ..."`). Without
  placeholders the message must be a substring of that text; with placeholders it must
  match the regular expression made of its fragments in order, each placeholder
  matching up to 200 characters of one literal, or that and one NUL and up to 200
  characters of the next (the value of one expression between two literals); leading
  and trailing placeholders are dropped, with the spaces next to them. So the fragments must sit in one assertion's
  string, or in two or more literals joined by single expressions, in order.

Check 2 (the source prints it): a leading tool prefix "gala-x: error: " /
  "gala-x: warning: " / "error: " / "warning: " is dropped (tools/tool_main.h and
  lib/core/log.cpp add it); every remaining fragment, trimmed of spaces and ",:;()",
  that is at least 8 characters long must occur in the string literals of lib/, tools/
  or scripts/ (C++, Python, and the JSON Schemas in schemas/ as raw text). Messages
  built with fmt::format or `+` have their variable parts where the document has
  placeholders, so the fragments are what the source spells out. A fragment that is not
  found whole passes when one cut splits it into two parts that are each found (again
  trimmed) or shorter than 8 characters, at least one of them found: a message made of
  two literals with nothing variable between them, as in
  `"camera '" + cam + "' pose"` followed by `"'s last row is not [0 0 0 1]"`.
  A message with no fragment of 8 characters cannot be located and fails.
  (CLI11) rows: option tokens ("--name") and the first word (the option or argument
  name) must occur in a tools/ string literal; the text between them is checked as
  above against CLI11's headers (found through --cli11-include, $GALA_CLI11_INCLUDE, the
  CLI11_DIR of a CMakeCache.txt in the working folder's ancestors or ROOT/build, or
  /usr/include, /usr/local/include).

Prints one line per failure (and per pass with -v), then "N passed, M failed"; exits 0
only when nothing failed.
"""

import argparse
import os
import re
import sys

PLACEHOLDER = re.compile(r"<[A-Za-z][A-Za-z0-9_.\-]*>|…")
PREFIX = re.compile(r"^(?:[A-Za-z0-9_.\-]+: )?(?:error|warning): ")
MIN_FRAGMENT = 8
GAP = 200
SEP = "\x00"


# ---------------------------------------------------------------------------------------
# string literals of C++ and Python sources

_CPP_SIMPLE = {"n": "\n", "t": "\t", "r": "\r", "0": "\0", "\\": "\\", '"': '"', "'": "'", "?": "?",
               "a": "\a", "b": "\b", "f": "\f", "v": "\v"}


def _cpp_unescape(body):
    out, i = [], 0
    while i < len(body):
        c = body[i]
        if c != "\\" or i + 1 >= len(body):
            out.append(c)
            i += 1
            continue
        n = body[i + 1]
        if n == "x":
            m = re.match(r"[0-9A-Fa-f]+", body[i + 2:])
            if m:
                out.append(chr(int(m.group(0), 16) & 0xFF))
                i += 2 + len(m.group(0))
                continue
        if n in "01234567":
            m = re.match(r"[0-7]{1,3}", body[i + 1:])
            out.append(chr(int(m.group(0), 8)))
            i += 1 + len(m.group(0))
            continue
        if n in "uU":
            k = 4 if n == "u" else 8
            h = body[i + 2:i + 2 + k]
            if re.fullmatch(r"[0-9A-Fa-f]{%d}" % k, h):
                out.append(chr(int(h, 16)))
                i += 2 + k
                continue
        out.append(_CPP_SIMPLE.get(n, n))
        i += 2
    return "".join(out)


def cpp_literals(text):
    """The file's string literals: adjacent ones joined, the others separated by SEP."""
    out, pending, i, n = [], None, 0, len(text)
    ident = re.compile(r"[A-Za-z0-9_]")
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = n if j < 0 else j + 2
            continue
        if c.isspace():
            i += 1
            continue
        m = re.match(r'(?:u8|u|U|L)?R"([^()\\\s]{0,16})\(', text[i:i + 40])
        if m and (i == 0 or not ident.match(text[i - 1])):
            end = text.find(")" + m.group(1) + '"', i + m.end())
            end = n if end < 0 else end
            s = text[i + m.end():end]
            pending = s if pending is None else pending + s
            i = end + len(m.group(1)) + 2
            continue
        m = re.match(r'(?:u8|u|U|L)?"', text[i:i + 3])
        if m and (i == 0 or not ident.match(text[i - 1]) or m.end() == 1):
            j = i + m.end()
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            s = _cpp_unescape(text[i + m.end():j])
            pending = s if pending is None else pending + s
            i = j + 1
            continue
        if c == "'":
            if i > 0 and text[i - 1].isalnum():  # a digit separator: 1'000
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != "'" and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            i = j + 1
            if pending is not None:
                out.append(pending)
                pending = None
            continue
        if pending is not None:
            out.append(pending)
            pending = None
        i += 1
    if pending is not None:
        out.append(pending)
    return SEP.join(out)


_PY_SIMPLE = {"n": "\n", "t": "\t", "r": "\r", "0": "\0", "\\": "\\", '"': '"', "'": "'", "a": "\a", "b": "\b",
              "f": "\f", "v": "\v", "\n": ""}


def _py_unescape(body):
    out, i = [], 0
    while i < len(body):
        c = body[i]
        if c != "\\" or i + 1 >= len(body):
            out.append(c)
            i += 1
            continue
        n = body[i + 1]
        if n == "x" and re.fullmatch(r"[0-9A-Fa-f]{2}", body[i + 2:i + 4]):
            out.append(chr(int(body[i + 2:i + 4], 16)))
            i += 4
            continue
        if n in "uU":
            k = 4 if n == "u" else 8
            h = body[i + 2:i + 2 + k]
            if re.fullmatch(r"[0-9A-Fa-f]{%d}" % k, h):
                out.append(chr(int(h, 16)))
                i += 2 + k
                continue
        if n in _PY_SIMPLE:
            out.append(_PY_SIMPLE[n])
        else:
            out.append("\\" + n)
        i += 2
    return "".join(out)


def py_literals(text):
    out, pending, i, n = [], None, 0, len(text)
    start = re.compile(r"([rRbBfFuU]{0,2})('''|\"\"\"|'|\")")
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c.isspace() or c == "\\":
            i += 1
            continue
        m = start.match(text, i)
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")) and \
                all(ch in "rRbBfFuU" for ch in m.group(1)):
            q = m.group(2)
            j = m.end()
            while j < n and not text.startswith(q, j):
                if text[j] == "\\":
                    j += 2
                    continue
                if len(q) == 1 and text[j] == "\n":
                    break
                j += 1
            body = text[m.end():j]
            s = body if "r" in m.group(1).lower() else _py_unescape(body)
            pending = s if pending is None else pending + s
            i = j + len(q)
            continue
        if pending is not None:
            out.append(pending)
            pending = None
        m = re.match(r"[A-Za-z0-9_]+", text[i:])
        i += len(m.group(0)) if m else 1
    if pending is not None:
        out.append(pending)
    return SEP.join(out)


def literals_of(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    if path.endswith(".py"):
        return py_literals(text)
    if path.endswith(".json"):
        return text
    return cpp_literals(text)


def files_under(root, exts):
    found = []
    for d, subdirs, names in os.walk(root):
        subdirs[:] = sorted(s for s in subdirs if not s.startswith("."))
        for name in sorted(names):
            if name.endswith(exts):
                found.append(os.path.join(d, name))
    return found


# ---------------------------------------------------------------------------------------
# the document

def split_cells(line):
    """Cells of a table row; "\\|" does not split."""
    s = line.strip()
    if s.startswith("|"):
        s = s[1:]
    if s.endswith("|") and not s.endswith("\\|"):
        s = s[:-1]
    cells, cur, i = [], [], 0
    while i < len(s):
        if s[i] == "\\" and i + 1 < len(s) and s[i + 1] == "|":
            cur.append("\\|")
            i += 2
            continue
        if s[i] == "|":
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(s[i])
        i += 1
    cells.append("".join(cur).strip())
    return cells


def code_spans(cell):
    """(spans, rest): the code spans of a cell and the text outside them."""
    spans, rest, i = [], [], 0
    while i < len(cell):
        if cell[i] == "`":
            j = i
            while j < len(cell) and cell[j] == "`":
                j += 1
            ticks = cell[i:j]
            end = cell.find(ticks, j)
            while end >= 0 and end + len(ticks) < len(cell) and cell[end + len(ticks)] == "`":
                end = cell.find(ticks, end + len(ticks) + 1)
            if end < 0:
                rest.append(cell[i:])
                break
            body = cell[j:end]
            if len(body) >= 2 and body[0] == " " and body[-1] == " " and body.strip():
                body = body[1:-1]
            spans.append(body.replace("\\|", "|"))
            i = end + len(ticks)
            continue
        rest.append(cell[i])
        i += 1
    return spans, "".join(rest)


class Row:
    def __init__(self, line_no, section, input_text, message, cli11, where_spans, malformed):
        self.line_no = line_no
        self.section = section
        self.input_text = input_text
        self.message = message
        self.cli11 = cli11
        self.where_spans = where_spans
        self.malformed = malformed


def parse_doc(path):
    rows, section, header, lines = [], "", None, open(path, encoding="utf-8").read().split("\n")
    for k, line in enumerate(lines, 1):
        if line.startswith("#"):
            section = line.lstrip("#").strip()
            header = None
            continue
        if not line.lstrip().startswith("|"):
            header = None
            continue
        cells = split_cells(line)
        if header is None:
            header = [c.strip().lower() for c in cells]
            continue
        if all(re.fullmatch(r":?-{3,}:?", c.strip()) for c in cells if c.strip()):
            continue
        if "message" not in header:
            continue
        mi = header.index("message")
        checked = [i for i, h in enumerate(header) if h in ("where", "check")]
        if len(cells) != len(header):
            rows.append(Row(k, section, cells[0] if cells else "", None, False, [],
                            f"{len(cells)} cells, the header has {len(header)}"))
            continue
        cell = cells[mi]
        where = [span for i in checked for span in code_spans(cells[i])[0]]
        if cell == "—":
            rows.append(Row(k, section, cells[0], None, False, where, None))
            continue
        spans, rest = code_spans(cell)
        rest = rest.strip()
        cli11 = rest == "(CLI11)"
        if len(spans) != 1 or (rest and not cli11):
            rows.append(Row(k, section, cells[0], None, False, where,
                            "the message cell must hold exactly one `code span` (optionally then \"(CLI11)\"), or \"—\""))
            continue
        rows.append(Row(k, section, cells[0], spans[0], cli11, where, None))
    return rows


# ---------------------------------------------------------------------------------------
# matching

def fragments(message):
    return PLACEHOLDER.split(message)


def test_pattern(message):
    parts = fragments(message)
    lead, trail = len(parts) > 1 and parts[0] == "", len(parts) > 1 and parts[-1] == ""
    while parts and parts[0] == "":
        parts.pop(0)
    while parts and parts[-1] == "":
        parts.pop()
    if not parts:
        return None
    # text after a leading (before a trailing) placeholder may start (end) a literal
    if lead:
        parts[0] = parts[0].lstrip()
    if trail:
        parts[-1] = parts[-1].rstrip()
    # literal text of the same literal, or an expression between two literals (one NUL)
    gap = "(?:[^\\x00]{0,%d}?(?:\\x00[^\\x00]{0,%d}?)?)" % (GAP, GAP)
    return re.compile(gap.join(re.escape(p) for p in parts))


def find_in_tests(message, tests):
    """The test files whose literals hold the message (placeholders matched as above)."""
    if not PLACEHOLDER.search(message):
        return [p for p, t in tests if message in t]
    pat = test_pattern(message)
    if pat is None:
        return []
    return [p for p, t in tests if pat.search(t)]


TRIM = " ,:;()"


def checkable(fragment):
    f = fragment.strip(TRIM)
    return f if len(f) >= MIN_FRAGMENT else None


def in_source(fragment, corpus):
    """Whole, or split once into two parts each found (trimmed) or shorter than 8."""
    if fragment in corpus:
        return True
    for k in range(1, len(fragment)):
        a, b = checkable(fragment[:k]), checkable(fragment[k:])
        if (a or b) and (a is None or a in corpus) and (b is None or b in corpus):
            return True
    return False


def check_source(message, corpus):
    """Missing fragments (or a reason) for a message against one source text."""
    body = PREFIX.sub("", message, count=1)
    frags = [f for f in (checkable(x) for x in fragments(body)) if f]
    if not frags:
        return [f"no literal fragment of {MIN_FRAGMENT} characters to look for in the source"]
    return [f"fragment {f!r} is in no source literal" for f in frags if not in_source(f, corpus)]


def check_cli11(message, tools_corpus, cli11_corpus):
    if cli11_corpus is None:
        return ["CLI11's headers were not found (give --cli11-include)"]
    body = PREFIX.sub("", message, count=1)
    words = body.split(" ")
    names = [words[0]] + [w for w in words[1:] if w.startswith("--")]
    problems = []
    for name in names:
        name = name.strip(",:;'\"")
        if name and not re.search(r"(^|[\x00,\"])" + re.escape(name) + r"($|[\x00,\"])", tools_corpus):
            problems.append(f"option or argument {name!r} is in no tools/ string literal")
    rest = body
    for name in names:
        rest = rest.replace(name, "<name>", 1)
    for f in (checkable(x) for x in fragments(rest)):
        if f and not in_source(f, cli11_corpus):
            problems.append(f"fragment {f!r} is not in CLI11's headers")
    return problems


def find_cli11(root, given):
    candidates = []
    if given:
        candidates.append(given)
    if os.environ.get("GALA_CLI11_INCLUDE"):
        candidates.append(os.environ["GALA_CLI11_INCLUDE"])
    caches, d = [], os.getcwd()
    while True:
        caches.append(os.path.join(d, "CMakeCache.txt"))
        parent = os.path.dirname(d)
        if parent == d:
            break
        d = parent
    caches.append(os.path.join(root, "build", "CMakeCache.txt"))
    for cache in caches:
        if not os.path.isfile(cache):
            continue
        for line in open(cache, encoding="utf-8", errors="replace"):
            m = re.match(r"CLI11_DIR:PATH=(.*)", line.strip())
            if m and m.group(1) and not m.group(1).endswith("NOTFOUND"):
                p = m.group(1)
                for _ in range(5):  # <prefix>/share/cmake/CLI11 or <prefix>/lib/cmake/CLI11
                    p = os.path.dirname(p)
                    candidates.append(os.path.join(p, "include"))
    candidates += ["/usr/include", "/usr/local/include"]
    for c in candidates:
        d = c if os.path.basename(c.rstrip("/")) == "CLI" else os.path.join(c, "CLI")
        if os.path.isfile(os.path.join(d, "Error.hpp")):
            return d
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", required=True, help="repository root")
    ap.add_argument("--doc", default="docs/errors.md", help="the document, relative to the root")
    ap.add_argument("--cli11-include", default="", help="folder holding CLI/Error.hpp (or the CLI folder)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every check")
    a = ap.parse_args()
    root = os.path.abspath(a.root)
    doc = os.path.join(root, a.doc)
    passed, failed = 0, 0

    def fail(what):
        nonlocal failed
        failed += 1
        print("FAIL", what)

    if not os.path.isfile(doc):
        fail(f"{doc}: no such file")
        print(f"{passed} passed, {failed} failed")
        return 1

    tests = [(p, literals_of(p)) for p in files_under(os.path.join(root, "tests"), (".cpp", ".py"))
             if os.path.abspath(p) != os.path.abspath(__file__)]
    source_files = []
    for d in ("lib", "tools"):
        source_files += files_under(os.path.join(root, d), (".cpp", ".h", ".hpp"))
    source_files += files_under(os.path.join(root, "scripts"), (".py",))
    source_files += files_under(os.path.join(root, "schemas"), (".json",))
    corpus = SEP.join(literals_of(p) for p in source_files)
    tools_corpus = SEP.join(literals_of(p) for p in files_under(os.path.join(root, "tools"), (".cpp", ".h")))
    cli11_dir = find_cli11(root, a.cli11_include)
    cli11_corpus = None
    if cli11_dir:
        cli11_corpus = SEP.join(literals_of(p) for p in files_under(cli11_dir, (".hpp",)))

    rows = parse_doc(doc)
    messages = [r for r in rows if r.message is not None]
    if not messages:
        fail(f"{a.doc}: no table with a message column holds a message")
    for r in rows:
        where = f"{a.doc}:{r.line_no} ({r.section})"
        if r.malformed:
            fail(f"{where}: {r.malformed}")
            continue
        problems = []
        if r.message is not None:
            if not r.message.strip():
                problems.append("empty message")
            else:
                hits = find_in_tests(r.message, tests)
                if not hits:
                    problems.append("no test file's string literals hold it")
                problems += check_cli11(r.message, tools_corpus, cli11_corpus) if r.cli11 else \
                    check_source(r.message, corpus)
        for w in r.where_spans:
            if not find_in_tests(w, tests):
                problems.append(f"where part {w!r}: no test file's string literals hold it")
        if r.message is None and not r.where_spans:
            continue  # an exit-code-only row: nothing here to check
        label = repr(r.message) if r.message is not None else f"where {r.where_spans!r}"
        if problems:
            fail(f"{where}: {label}: " + "; ".join(problems))
        else:
            passed += 1
            if a.verbose:
                print("ok  ", f"{where}: {label}")
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
