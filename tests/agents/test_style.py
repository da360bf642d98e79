"""agents/ and configs/ follow STYLE.md where a check can say so."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HISTORY = re.compile(r"\bwas\b|\bnow\b|\bpreviously\b|\bused to\b|\d\s*(->|→)\s*\d",
                     re.IGNORECASE)
"""wording of a change's history ("was X, now Y", "100 -> 84 ns"): it belongs in the git log"""


def test_every_config_field_has_a_docstring_under_it():
    tree = ast.parse((ROOT / "agents" / "config.py").read_text())
    undocumented = []
    for cls in (node for node in tree.body if isinstance(node, ast.ClassDef)):
        if not any("dataclass" in ast.unparse(d) for d in cls.decorator_list):
            continue
        for field, following in zip(cls.body, cls.body[1:] + [None]):
            documented = (isinstance(following, ast.Expr)
                          and isinstance(following.value, ast.Constant)
                          and isinstance(following.value.value, str))
            if isinstance(field, ast.AnnAssign) and not documented:
                undocumented.append(f"{cls.name}.{field.target.id}")
    assert not undocumented


def _comments(path: Path):
    if path.suffix == ".py":
        import io
        import tokenize

        tokens = tokenize.generate_tokens(io.StringIO(path.read_text()).readline)
        return [(t.start[0], t.string) for t in tokens if t.type == tokenize.COMMENT]
    return [(n, line[line.index("#"):]) for n, line in enumerate(path.read_text().splitlines(), 1)
            if "#" in line]


@pytest.mark.parametrize("path", sorted((ROOT / "configs").rglob("*.y*ml"))
                         + sorted((ROOT / "agents").glob("*.py")),
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_comments_give_reasons_not_history(path):
    assert [(n, text) for n, text in _comments(path) if HISTORY.search(text)] == []
