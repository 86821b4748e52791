#!/usr/bin/env python3
"""ctest Lint.OneDrawPerCall: no call whose arguments draw from one generator
in two of them, and no operator with a draw in each of two operands.

C++ leaves the order in which a call's arguments are evaluated unspecified:
gcc evaluates them last to first, clang first to last. So
`Eigen::Vector2d(Uniform(rng, 0, 640), Uniform(rng, 0, 480))` gives other
numbers with another compiler: mvg-render rendered another dataset for the
same --seed, and under clang the suite met other data than its bars were set
on (docs/reliability.md). Draws go in statements of their own (or through
test::UniformVector2/3 and test::DrawVector2); a braced list `{a, b}`, the
declarators of one declaration, `?:`, `&&` and `||` are evaluated in order
and are fine.

A "draw" is any use of a generator named rng (rng, rng_, *rng) inside an
argument. Usage: one_draw_per_call.py SOURCE_DIR; checks itself on SAMPLE
first, prints each offending line as FILE:LINE and exits 1 if there is any.
"""
import os
import re
import sys

FOLDERS = ("lib", "synth", "tools", "bench", "tests", "fuzz")
DRAW = re.compile(r"\brng_?\b")

# What the check must find (the lines marked 1) and must let pass.
SAMPLE = """void f() {
  auto v = Eigen::Vector2d(U(rng, 0, 1), U(rng, 0, 2));  // 1
  Eigen::Vector3d w(a, b(rng), c(*rng));  // 1
  push({U(rng), U(rng)});
  const double a = U(rng), b = U(rng);
  for (int i = U(rng); i < U(rng); ++i) {}
  g(h(rng, 1), 2);  // f(rng, rng)
  s = "f(rng, rng)";
  x = U(rng) * U(rng);  // 1
  y = rng.Uniform() < 0.5 ? rng.Uniform() : rng.Uniform(1, 2);
  z = (U(rng) + 1) - V(rng);  // 1
  q = rng() % 7;
  c = rng.Uniform() < 0.6 && rng.Uniform() > 0.1;
  place(k, [&](int) { return RandomPose(scene, rng); }, other);
  m = Foo({U(rng)}, rng.Uniform());  // 1
}
"""


def strip(text):
    """Comments and string/char literals blanked out, line breaks kept."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(" " * (j - i))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def violations(text):
    """Line numbers of calls with draws in two or more of their arguments,
    and of expressions with draws in two operands of one operator."""
    text = strip(text)
    found = []
    # Each open group: [opener, line, draws in the current argument (count of
    # draw-holding operands since the last sequence point), arguments with
    # draws so far].
    stack = []
    line = 1
    i, n = 0, len(text)

    def draw_in_current(count=1):
        if not stack:
            return
        top = stack[-1]
        top[2] += count
        if top[2] == 2:
            found.append(line)

    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c in "([{":
            # What precedes a block's brace (a function's parameters, an if
            # or for head, a lambda's introducer) is complete.
            if c == "{" and stack:
                stack[-1][2] = 0
            stack.append([c, line, 0, 0])
        elif c in ")]}":
            if stack:
                opener, start, current, with_draws = stack.pop()
                with_draws += current > 0
                if opener == "(" and with_draws >= 2:
                    found.append(start)
                # A block's draws are its own; a braced list's count for
                # the call it is an argument of.
                if with_draws and (opener != "{" or (stack and stack[-1][0] == "(")):
                    draw_in_current()
        elif c == "," and stack and stack[-1][0] == "(":
            stack[-1][3] += stack[-1][2] > 0
            stack[-1][2] = 0
        elif c in ";?:" or text.startswith("&&", i) or text.startswith("||", i):
            # Sequence points within one argument: a statement's or a for
            # header's end, the conditional operator, && and ||; a braced
            # list's and a declaration's commas are sequenced too.
            if stack:
                if c == ";" and stack[-1][0] == "(":
                    stack[-1][3] = 0
                stack[-1][2] = 0
            if c in "&|":
                i += 2
                continue
        elif c == "," and stack:
            stack[-1][2] = 0
        else:
            m = DRAW.match(text, i) if (c == "r" and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_"))) else None
            if m:
                # A draw: the generator passed to a call (counted when the
                # call closes) or used directly (rng.Uniform(), rng()).
                if stack and stack[-1][0] == "(" and re.match(r"\s*[,)]", text[m.end():]):
                    stack[-1][2] = max(stack[-1][2], 1)
                else:
                    j = m.end()
                    while j < n and text[j] in " .":
                        j += 1
                    draw_in_current()
                i = m.end()
                continue
        i += 1
    return sorted(set(found))


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "."
    expected = [k + 1 for k, text in enumerate(SAMPLE.splitlines()) if text.endswith("// 1")]
    if violations(SAMPLE) != expected:
        print(f"error: the check itself finds lines {violations(SAMPLE)} of its sample, not {expected}")
        return 1
    bad = []
    for folder in FOLDERS:
        for dirpath, _, files in os.walk(os.path.join(root, folder)):
            for name in sorted(files):
                if not name.endswith((".cc", ".h")):
                    continue
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8") as f:
                    for number in violations(f.read()):
                        bad.append(f"{os.path.relpath(path, root)}:{number}")
    for entry in sorted(bad):
        print(f"{entry}: draws from rng in two arguments of one call or two operands of one operator"
              " (their order is the compiler's)")
    print(f"{len(bad)} lines with draws whose order is the compiler's", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
