#!/usr/bin/env python3
"""Comments that name what no longer exists: in every C++ file of a tree, the names a comment gives as
code (`Name()`, `a::B`, a CamelCase word in backticks) must appear in some file's code, and the files a
comment or a document names (`dir/file.cc`, `../scripts/x.sh`) must exist. A rename that leaves its old
name in a comment fails here. Exits 1 listing each stale name as FILE:LINE: NAME.
Usage: comment_names_test.py ROOT   (ROOT's files git tracks or does not ignore when it is a checkout, else every file;
tests/data, the fixtures, is left out)
"""
import os
import re
import subprocess
import sys

# Names of other projects a comment may cite: these libraries' namespaces and members, the nuScenes
# devkit's files (prediction/...: the baselines and the physics oracle follow them) and its dataset's.
EXTERNAL_NAMESPACES = {"std", "torch", "at", "c10", "absl", "grpc", "cv", "nlohmann", "prometheus", "CLI",
                       "testing", "google", "benchmark", "pugi"}
EXTERNAL_NAMES = {"as_double"}  # pugixml's
EXTERNAL_PATHS = ("prediction/", "maps/prediction/")
CODE_SUFFIXES = (".h", ".cc", ".cpp")
BUILD_SUFFIXES = ("CMakeLists.txt", ".cmake")  # their target names (mmst::tcmalloc) are names too
DOC_SUFFIXES = (".md", ".sh", ".py", "CMakeLists.txt", "Dockerfile")

TOKEN = re.compile(r"//[^\n]*|/\*.*?\*/|\"(?:\\.|[^\"\\\n])*\"|'(?:\\.|[^'\\\n])*'", re.S)
CALL = re.compile(r"(?<![\w.:>-])((?:[A-Za-z_]\w*::)*[A-Za-z_]\w*)\(\)")
QUALIFIED = re.compile(r"(?<![\w:])((?:[A-Za-z_]\w*::)+[A-Za-z_]\w*)")
TICKED = re.compile(r"`([^`]+)`")
CAMEL = re.compile(r"[A-Z]\w*[a-z]\w*[A-Z]\w*")
PATH = re.compile(r"(?<![\w/.$~-])((?:\.\./|[\w.-]+/)+[\w.-]+\.(?:h|cc|sh|py|proto|yaml|json|mmst))\b")
INCLUDE = re.compile(r"#\s*include\s*[<\"]([^>\"]+)[>\"]")


def files_of(root):
    if os.path.isdir(os.path.join(root, ".git")):
        out = subprocess.run(["git", "-C", root, "ls-files", "--cached", "--others", "--exclude-standard"], capture_output=True, text=True, check=True).stdout
        files = out.split()
    else:
        files = [os.path.relpath(os.path.join(d, f), root) for d, _, fs in os.walk(root) for f in fs]
    return sorted(f for f in files if not f.startswith("tests/data/") and os.path.isfile(os.path.join(root, f)))


def split_code(text):
    """(code, [(line, comment)]): string literals stay code (flag names, JSON keys are names too)."""
    code, comments, pos = [], [], 0
    for m in TOKEN.finditer(text):
        code.append(text[pos:m.start()])
        if m.group(0).startswith(("//", "/*")):
            comments.append((text.count("\n", 0, m.start()) + 1, m.group(0)))
        else:
            code.append(m.group(0))
        pos = m.end()
    code.append(text[pos:])
    return "".join(code), comments


def names_in(comment):
    # A comment's example code (its lines indented past the text's) shows names it makes up.
    comment = "\n".join(line for line in comment.splitlines() if not re.match(r"\s*//\s{3,}", line))
    names = set(CALL.findall(comment)) | set(QUALIFIED.findall(comment))
    names |= {t for t in TICKED.findall(comment) if CAMEL.fullmatch(t)}
    return names


def doc_lines(name, text):
    """The lines of a document or script where a path may be named: all of a document, a script's comments."""
    for i, line in enumerate(text.splitlines(), 1):
        if name.endswith(".md") or line.lstrip().startswith("#"):
            yield i, line


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    root = sys.argv[1]
    files = files_of(root)
    known = set(files)
    texts = {f: open(os.path.join(root, f), encoding="utf-8", errors="replace").read()
             for f in files if f.endswith(CODE_SUFFIXES + DOC_SUFFIXES + BUILD_SUFFIXES)}
    tokens, includes, places = set(), set(), []  # places: (file, line, text) where names or paths may stand
    for f, text in texts.items():
        if f.endswith(CODE_SUFFIXES):
            code, comments = split_code(text)
            tokens.update(re.findall(r"[A-Za-z_]\w*", code))
            includes.update(INCLUDE.findall(code))
            places += [(f, line, c, True) for line, c in comments]
        if f.endswith(BUILD_SUFFIXES):
            tokens.update(re.findall(r"[A-Za-z_]\w*", text))
        if not f.endswith(CODE_SUFFIXES):
            places += [(f, line, t, False) for line, t in doc_lines(f, text)]

    def path_known(f, p):
        if p.split("/")[0].isupper() or p.startswith(EXTERNAL_PATHS) or p in includes:
            return True  # a placeholder (DIR/dataset.json), another project's file, a library header
        if p.startswith("../"):
            return os.path.normpath(os.path.join(os.path.dirname(f), p)) in known
        return p in known or any(k.endswith("/" + p) for k in known)

    stale = []
    for f, line, text, is_code in places:
        if is_code:
            for n in sorted(names_in(text)):
                parts = n.split("::")
                if parts[0] in EXTERNAL_NAMESPACES or n in EXTERNAL_NAMES:
                    continue
                if any(p not in tokens for p in parts):
                    stale.append(f"{f}:{line}: {n}")
        stale += [f"{f}:{line}: {p}" for p in sorted(set(PATH.findall(text))) if not path_known(f, p)]
    for s in stale:
        print(s)
    print(f"comment_names: {len(stale)} stale names in {len(places)} comments and document lines of {len(texts)} files")
    sys.exit(1 if stale else 0)


if __name__ == "__main__":
    main()
