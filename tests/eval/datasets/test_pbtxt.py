"""The hand-written text-format parser on KeyPose's message shapes and on broken text."""
import pytest

from eval.datasets.pbtxt import PbtxtError, parse

DATA_PARAMS = """resx: 1280
resy: 720
num_kp: 2
camera {
  fx: 675.61713
  fy: 675.61713
  cx: 632.1181
  cy: 338.28537
  baseline: 0.120007
  resx: 1280.0
  resy: 720.0
}
"""


def test_data_params_and_repeated_nested_messages_parse_in_order():
    params = parse(DATA_PARAMS)
    assert params["resx"] == [1280] and params["num_kp"] == [2]
    assert params["camera"][0]["baseline"] == [0.120007] and params["camera"][0]["resy"] == [720.0]
    targets = parse("kp_target { transform { element: 1 element: -2.5e-3 } keypoints { u: 4 v: 5 } keypoints { u: 6 } }\n"
                    "# a comment\nproj_targets: < camera { fx: 1 } >\nmirrored: false name: \"a \\\"b\\\"\"")
    kp = targets["kp_target"][0]
    assert kp["transform"][0]["element"] == [1, -0.0025]
    assert [k["u"] for k in kp["keypoints"]] == [[4], [6]]
    assert targets["proj_targets"][0]["camera"][0]["fx"] == [1]
    assert targets["mirrored"] == [False] and targets["name"] == ['a "b"']


@pytest.mark.parametrize("text, message", [
    ("camera {\n  fx: 1\n", "line 1: message opened here is never closed"),
    ("a: 1\n}\n", "line 2: '}' closes nothing"),
    ("a {\n  fx 2\n}", "line 2: expected ':' or '{' after field 'fx'"),
    ("a: 1.2.3", "line 1: '1.2.3' is not a number"),
    ("a:\n", "line 1: field 'a' has no value"),
    ("\n\n  @", "line 3: expected a field name, got '@'"),
])
def test_broken_text_names_the_line(text, message):
    with pytest.raises(PbtxtError, match=message):
        parse(text)
