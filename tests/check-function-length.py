#!/usr/bin/env python3
"""Fails when a function in the source tree (not tests/) is longer than the limit.

A function's length is what clang-tidy's readability-function-size counts as its lines: the
line of its body's closing brace minus the line of its opening brace, blank lines and
comments included, on the clang-formatted file. Clang-tidy needs every file compiled;
this reads the text instead, so it runs in the format stage in well under a second: it
blanks comments, string and character literals and preprocessor lines, then follows the
braces, telling a function body from a namespace, a class, an enum or an initializer by the
text before its brace. Lambdas and local classes count toward the function they are in.

  python3 tests/check-function-length.py [--limit N] [--list] [--self-test] [FILE...]

Without files it reads every tracked .cc and .h under the source folders. --list prints
every function with its length, longest first, instead of failing.
"""

import argparse
import re
import signal
import subprocess
import sys
from pathlib import Path

SOURCE_FOLDERS = ["common", "learner", "worker", "deploy", "proto", "python"]
# Clang-tidy's count of "~80 lines": bodies of 80 lines pass, 81 fail.
DEFAULT_LIMIT = 80
# Functions over the limit that are known and waiting: (file, name) -> the reason, named
# in the output each time, so the list cannot grow unseen. Remove an entry when its
# function is split.
KNOWN_LONG = {}

RAW_STRING = re.compile(r'R"([^()\\ ]{0,16})\(')
KEYWORD_SCOPE = re.compile(r"\b(namespace|class|struct|union|enum|extern)\b")
TEMPLATE_PREFIX = re.compile(r"^\s*template\s*<")
FUNCTION_NAME = re.compile(r"(operator\s*(?:\(\)|[^\s(]+)|[A-Za-z_~][\w:~]*)\s*\(")
# After the parameter list: qualifiers a function body's brace may follow.
BODY_SUFFIX = re.compile(r"(\)|\bconst|\boverride|\bfinal|\bnoexcept|&|\btry)\s*$")
CONSTRUCTOR_INITIALIZERS = re.compile(r"\)\s*(noexcept\s*)?:(?!:)")


def blank(text):
    """`text` with comments, literals and preprocessor lines as spaces; newlines kept."""
    out = []
    i, n = 0, len(text)
    at_line_start = True
    while i < n:
        c = text[i]
        if c == "\n":
            out.append(c)
            i += 1
            at_line_start = True
            continue
        if at_line_start and c == "#":
            # A preprocessor line, with its backslash continuations.
            while i < n and text[i] != "\n":
                if text[i] == "\\" and i + 1 < n and text[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        if not c.isspace():
            at_line_start = False
        if text.startswith("//", i):
            while i < n and text[i] != "\n":
                out.append(" ")
                i += 1
            continue
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
            continue
        raw = RAW_STRING.match(text, i)
        if raw and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            end = text.find(")" + raw.group(1) + '"', raw.end())
            end = n if end < 0 else end + len(raw.group(1)) + 2
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:end - 1]) + '"')
            i = end
            continue
        if c in "\"'":
            # A digit separator (1'000'000) is not a character literal.
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c)
            i = j + 1
            continue
        out.append(c)
        i += 1
    return "".join(out)


def function_name(head):
    head = " ".join(head.split())
    if TEMPLATE_PREFIX.match(head):
        # Skip the template's angle brackets, which may hold parentheses of their own.
        depth, k = 0, head.index("<")
        for k in range(head.index("<"), len(head)):
            depth += {"<": 1, ">": -1}.get(head[k], 0)
            if depth == 0:
                break
        head = head[k + 1:]
    match = FUNCTION_NAME.search(head)
    return match.group(1) if match else head.strip()[:40]


def is_function_head(head):
    head = head.strip()
    if "(" not in head or "=" in re.sub(r"(==|!=|<=|>=|operator\s*\S+)", "", head):
        return False
    if TEMPLATE_PREFIX.match(head):
        return True
    return bool(BODY_SUFFIX.search(head) or "->" in head[head.rfind(")"):])


def functions(text):
    """(name, first line, body lines) of every function defined outside a function body."""
    found = []
    stack = []  # per open brace: "scope" (namespace, class), "function", "block" or "skip"
    head_start = 0
    line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        in_function = any(kind in ("function", "skip") for kind, _, _ in stack)
        if c == "{":
            head = text[head_start:i]
            if in_function:
                stack.append(("block", line, None))
            elif KEYWORD_SCOPE.search(head.split("(")[0]) and not is_function_head(head):
                enum = re.search(r"\benum\b", head)
                stack.append(("skip" if enum else "scope", line, None))
                head_start = i + 1
            elif CONSTRUCTOR_INITIALIZERS.search(head) and re.search(r"[\w>]\s*$", head):
                # A member's brace initializer in a constructor's list: part of the head.
                depth = 0
                while i < n:
                    depth += {"{": 1, "}": -1}.get(text[i], 0)
                    line += text[i] == "\n"
                    if depth == 0:
                        break
                    i += 1
            elif is_function_head(head):
                leading = head[:len(head) - len(head.lstrip())]
                first = line - head.count("\n") + leading.count("\n")
                stack.append(("function", line, (function_name(head), first)))
            else:
                stack.append(("skip", line, None))
        elif c == "}":
            if stack:
                kind, opened, named = stack.pop()
                if kind == "function":
                    found.append((named[0], named[1], line - opened))
            if not any(kind in ("function", "skip") for kind, _, _ in stack):
                head_start = i + 1
        elif c == ";" and not in_function:
            head_start = i + 1
        i += 1
    return found


# The self-test's sample: what trips a brace counter, with clang-tidy's counts (clang-tidy
# 14, readability-function-size, LineThreshold 0, on this text compiled as C++20).
SELF_TEST_SAMPLE = r'''#include <string>
namespace outer {
namespace {
constexpr int kTable[] = {1, 2,
                          3};
const auto kLambda = [](int x) {
  return x + 1;
};
}  // namespace

enum class Color {
  kRed,
  kBlue,
};

struct Widget {
  explicit Widget(int a) : a_{a}, b_(a) {
    a_ += 1;
    b_ += 2;
  }
  int operator()(int x) const {
    return x
        + a_;
  }
  int a_;
  int b_;
};

template <typename T>
T Twice(T value) {
  // a brace in a comment: {
  const char* text = "}}}";
  const char brace = '{';
  const std::string raw = R"x(})}")x";
  /* { */
  return value + value + text[0] + brace + raw.size();
}

int Outer(int n) {
  struct Local {
    int Get() { return 1; }
  };
  auto inner = [&] {
    return n;
  };
  return inner() + Local().Get() + 1'000;
}

}  // namespace outer
'''
SELF_TEST_EXPECTED = {("Widget", 3), ("operator()", 3), ("Twice", 7), ("Outer", 8)}


def self_test():
    found = {(name, lines) for name, _, lines in functions(blank(SELF_TEST_SAMPLE))}
    if found != SELF_TEST_EXPECTED:
        print(f"check-function-length: self-test: required {sorted(SELF_TEST_EXPECTED)}, "
              f"got {sorted(found)}", file=sys.stderr)
        return 1
    print("check-function-length: self-test passed")
    return 0


def tracked_sources(root):
    listed = subprocess.run(["git", "-C", str(root), "ls-files", "--", *SOURCE_FOLDERS],
                            check=True, capture_output=True, text=True).stdout.split()
    return [root / name for name in listed if name.endswith((".cc", ".h"))]


def main():
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # `| head` ends the listing quietly
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=int, default=DEFAULT_LIMIT)
    parser.add_argument("--list", action="store_true", help="print every function, longest first")
    parser.add_argument("--self-test", action="store_true",
                        help="count a sample against clang-tidy's numbers for it")
    parser.add_argument("files", nargs="*", type=Path)
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    root = Path(__file__).resolve().parent.parent
    files = args.files or tracked_sources(root)
    rows = []
    for path in files:
        for name, first, lines in functions(blank(path.read_text())):
            shown = path.resolve().relative_to(root) if path.resolve().is_relative_to(root) else path
            rows.append((lines, f"{shown}:{first}", name))
    rows.sort(key=lambda row: (-row[0], row[1]))
    if args.list:
        for lines, where, name in rows:
            print(f"{lines:5d}  {where}  {name}")
        return 0
    long_ones = []
    for lines, where, name in rows:
        if lines <= args.limit:
            continue
        reason = KNOWN_LONG.get((where.rsplit(":", 1)[0], name))
        if reason:
            print(f"check-function-length: known: {where}: {name}: {lines} lines ({reason})")
        else:
            long_ones.append((lines, where, name))
    if long_ones:
        print(f"check-function-length: {len(long_ones)} function(s) over {args.limit} lines "
              "(split them into named steps):", file=sys.stderr)
        for lines, where, name in long_ones:
            print(f"  {where}: {name}: {lines} lines", file=sys.stderr)
        return 1
    known = sum(1 for row in rows if row[0] > args.limit)
    print(f"check-function-length: {len(rows)} functions in {len(files)} files, none over "
          f"{args.limit} lines" + (f" but the {known} known" if known else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
