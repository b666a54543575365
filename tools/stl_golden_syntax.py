"""vtla's STL text syntax in Python, and its translation to stljax and rtamt.

Shared by tools/stl_golden.py and tools/bench-stl.  The parser follows the
grammar of src/stl/parse.rs (unary operators bind tightest, then U, which is
non-associative, then &, then |); it is written here independently so the
golden vectors do not depend on vtla's own parser.
"""
import re

PREDICATES = ["inA", "inB", "inC", "obs"]

# --------------------------------------------------------------------------- parser
KEYWORDS = {"F", "G", "U", "true", "false"}
TOKEN = re.compile(r"\s*(?:(?P<num>\d+)|(?P<id>[A-Za-z_][A-Za-z0-9_]*)|(?P<sym>[!&|()\[\],]))")


def tokenize(text):
    pos, out = 0, []
    text = text.rstrip()
    while pos < len(text):
        m = TOKEN.match(text, pos)
        if not m:
            raise ValueError("bad character at %d in %r" % (pos, text))
        out.append(m.group("num") or m.group("id") or m.group("sym"))
        pos = m.end()
    return out


class Parser:
    """AST: ('pred', n) ('true',) ('false',) ('not', x) ('and', [..]) ('or', [..])
    ('F', a, b, x) ('G', a, b, x) ('U', a, b, l, r)."""

    def __init__(self, text):
        self.t, self.i = tokenize(text), 0

    def peek(self):
        return self.t[self.i] if self.i < len(self.t) else None

    def take(self, want=None):
        tok = self.peek()
        if tok is None or (want is not None and tok != want):
            raise ValueError("expected %r, got %r" % (want, tok))
        self.i += 1
        return tok

    def parse(self):
        f = self.or_()
        if self.peek() is not None:
            raise ValueError("trailing %r" % self.peek())
        return f

    def nary(self, sub, sym, tag):
        xs = [sub()]
        while self.peek() == sym:
            self.take()
            xs.append(sub())
        return xs[0] if len(xs) == 1 else (tag, xs)

    def or_(self):
        return self.nary(self.and_, "|", "or")

    def and_(self):
        return self.nary(self.until, "&", "and")

    def interval(self):
        self.take("[")
        a = int(self.take())
        self.take(",")
        b = int(self.take())
        self.take("]")
        assert a <= b
        return a, b

    def until(self):
        left = self.unary()
        if self.peek() == "U":
            self.take()
            a, b = self.interval()
            right = self.unary()
            if self.peek() == "U":
                raise ValueError("U is non-associative")
            return ("U", a, b, left, right)
        return left

    def unary(self):
        tok = self.peek()
        if tok == "!":
            self.take()
            return ("not", self.unary())
        if tok in ("F", "G"):
            self.take()
            a, b = self.interval()
            return (tok, a, b, self.unary())
        if tok == "(":
            self.take()
            f = self.or_()
            self.take(")")
            return f
        if tok in ("true", "false"):
            self.take()
            return (tok,)
        if tok is not None and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", tok) and tok not in KEYWORDS:
            self.take()
            return ("pred", tok)
        raise ValueError("unexpected %r" % tok)


def parse(text):
    return Parser(text).parse()


def has_until(f):
    if f[0] == "U":
        return True
    return any(has_until(c) for c in children(f))


def children(f):
    k = f[0]
    if k == "not":
        return [f[1]]
    if k in ("and", "or"):
        return f[1]
    if k in ("F", "G"):
        return [f[3]]
    if k == "U":
        return [f[3], f[4]]
    return []


def count_nodes(f):
    return 1 + sum(count_nodes(c) for c in children(f))


# ------------------------------------------------------------------------- stljax
def to_stljax(f):
    """stljax formula (stljax.formula.*) for AST f; predicates read column PREDICATES.index(name)."""
    import stljax.formula as sj

    k = f[0]
    if k == "pred":
        i = PREDICATES.index(f[1])
        return sj.Predicate(f[1], lambda x, i=i: x[..., i]) > 0.0
    if k == "not":
        return sj.Negation(to_stljax(f[1]))
    if k in ("and", "or"):
        cs = [to_stljax(c) for c in f[1]]
        acc = cs[0]
        for c in cs[1:]:
            acc = sj.And(acc, c) if k == "and" else sj.Or(acc, c)
        return acc
    if k == "F":
        return sj.Eventually(to_stljax(f[3]), interval=[f[1], f[2]])
    if k == "G":
        return sj.Always(to_stljax(f[3]), interval=[f[1], f[2]])
    if k == "U":
        return sj.Until(to_stljax(f[3]), to_stljax(f[4]), interval=[f[1], f[2]])
    raise ValueError("stljax: unsupported %r" % (k,))


# -------------------------------------------------------------------------- rtamt
def to_rtamt(f, inclusive=False):
    """rtamt text for AST f; with inclusive=True every l U[a,b] r becomes l U[a,b] (l & r)."""
    k = f[0]
    if k == "pred":
        return "(%s >= 0)" % f[1]
    if k == "not":
        return "not(%s)" % to_rtamt(f[1], inclusive)
    if k in ("and", "or"):
        return "(" + (" %s " % k).join(to_rtamt(c, inclusive) for c in f[1]) + ")"
    if k == "F":
        return "eventually[%d,%d](%s)" % (f[1], f[2], to_rtamt(f[3], inclusive))
    if k == "G":
        return "always[%d,%d](%s)" % (f[1], f[2], to_rtamt(f[3], inclusive))
    if k == "U":
        l, r = to_rtamt(f[3], inclusive), to_rtamt(f[4], inclusive)
        if inclusive:
            r = "(%s and %s)" % (l, r)
        return "((%s) until[%d,%d] (%s))" % (l, f[1], f[2], r)
    raise ValueError("rtamt: unsupported %r" % (k,))
