"""Safe XML parsing and UWSim's value rules (uwscene.xmlutil)."""
from __future__ import annotations

import math
import socket
import time

import pytest

from uwscene.errors import Diagnostics, SceneError
from uwscene.xmlutil import (fmt_float, parse_bool_attr, parse_flag, parse_float, parse_floats,
                             parse_int, parse_xml_file, parse_xml_string, require)

BOMB_LIMIT_S = 1.0   # an entity bomb must be refused well under this


def _err(fn, *a):
    with pytest.raises(SceneError) as ei:
        fn(*a)
    return ei.value


def test_billion_laughs_refused_fast():
    levels = "".join(f'<!ENTITY l{i} "{"&l%d;" % (i - 1) * 10}">' for i in range(1, 10))
    doc = f'<?xml version="1.0"?>\n<!DOCTYPE r [\n<!ENTITY l0 "lol">{levels}]>\n<r>&l9;</r>'
    t0 = time.perf_counter()
    e = _err(parse_xml_string, doc, "bomb.xml")
    assert time.perf_counter() - t0 < BOMB_LIMIT_S
    assert e.file == "bomb.xml" and e.line == 3 and "entity" in e.message


def test_external_entity_refused(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET")
    doc = f'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY xxe SYSTEM "file://{secret}">]>\n<r>&xxe;</r>'
    e = _err(parse_xml_string, doc, "x.xml")
    assert "TOPSECRET" not in str(e) and e.line == 2


def test_parameter_entity_refused():
    doc = '<?xml version="1.0"?>\n<!DOCTYPE r [\n  <!ENTITY % p SYSTEM "http://127.0.0.1:9/p.dtd"> %p;]>\n<r/>'
    assert _err(parse_xml_string, doc, "p.xml").line == 3


def test_undeclared_entity_from_external_dtd_refused():
    doc = '<?xml version="1.0"?>\n<!DOCTYPE r SYSTEM "r.dtd">\n<r>\n<a>&ext;</a></r>'
    e = _err(parse_xml_string, doc, "u.xml")
    assert e.line == 4 and "&ext;" in e.message


def test_network_dtd_never_fetched():
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(0.2)
    port = srv.getsockname()[1]
    try:
        root = parse_xml_string(f'<?xml version="1.0"?>\n<!DOCTYPE r SYSTEM '
                                f'"http://127.0.0.1:{port}/r.dtd">\n<r><a>1</a></r>', "n.xml")
        assert root.tag == "r" and root[0].text == "1"
        with pytest.raises(socket.timeout):
            srv.accept()   # nobody connected
    finally:
        srv.close()


@pytest.mark.parametrize("doc,line,word", [
    ("<a>\n<b>\n", 3, "Premature end"),
    ("<a>\n<b></c>\n</a>", 2, "mismatch"),
    ("", 1, "empty"),
    ("<a>\n</a>\n<b/>", 3, "Extra content"),
])
def test_malformed_reports_line(doc, line, word):
    e = _err(parse_xml_string, doc, "m.xml")
    assert e.line == line and word in e.message
    assert str(e).startswith(f"m.xml:{line}: error: malformed XML")
    assert "\n" not in str(e)


def test_file_missing_and_on_disk(tmp_path):
    e = _err(parse_xml_file, tmp_path / "nope.xml")
    assert "cannot read" in e.message
    f = tmp_path / "t.xml"
    f.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<r>\n  <x> 1.5 </x>\n</r>')
    root = parse_xml_file(f)
    assert root.find("x").sourceline == 3


def test_string_with_encoding_declaration():
    assert parse_xml_string('<?xml version="1.0" encoding="ISO-8859-1"?><r>é</r>').text == "é"


def test_require():
    root = parse_xml_string("<r>\n<a/>\n<b/></r>", "q.xml")
    assert require(root, "b", "q.xml").sourceline == 3
    e = _err(require, root, "c", "q.xml")
    assert e.line == 1 and "<c>" in e.message and "<r>" in e.message


@pytest.mark.parametrize("text,value", [
    ("1.5", 1.5), (" \t-2e-3\t ", -2e-3), ("M_PI", math.pi), ("-M_PI", -math.pi),
    ("M_PI_2", math.pi / 2), ("-M_PI_4", -math.pi / 4), (".5", 0.5), ("3.", 3.0),
    ("\n  7\n", 7.0), ("+4", 4.0),
])
def test_parse_float_accepts(text, value):
    assert parse_float(text, "f", 1) == value


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "1e999", "abc", "", "1 2", "1\n2",
                                  "0x10", "M_PI/2", "1,5", "--1"])
def test_parse_float_rejects(text):
    e = _err(parse_float, text, "f.xml", 7)
    assert e.line == 7 and "expected" in e.message


def test_parse_int_and_flags():
    assert parse_int(" 42 ", "f", 1) == 42
    assert parse_int("-3", "f", 1) == -3
    _err(parse_int, "1.5", "f", 1)
    d = Diagnostics()
    assert parse_flag("1", "f", 2, 0, d) == 1
    assert parse_flag("7", "f", 2, 0, d) == 0 and len(d.warnings) == 1
    assert "f:2: warning" in d.warnings[0]
    _err(parse_flag, "7", "f", 2, 0, Diagnostics(strict=True))
    assert parse_bool_attr(None, "f", 1, True) is True
    assert parse_bool_attr("false", "f", 1, True) is False
    _err(parse_bool_attr, "yes", "f", 1, True)


def test_parse_floats_and_format():
    root = parse_xml_string("<p><x>1</x><y>M_PI</y><z> -2.5 </z></p>", "f")
    assert parse_floats(root, ("x", "y", "z"), "f") == (1.0, math.pi, -2.5)
    bad = parse_xml_string("<p><x>1</x>\n<y>nan</y><z>0</z></p>", "f")
    assert _err(parse_floats, bad, ("x", "y", "z"), "f").line == 2
    for v in (0.1, 1.0, -3.14, 1e-7, 1e22, math.pi):
        assert float(fmt_float(v)) == v
    assert fmt_float(2.0) == "2"
