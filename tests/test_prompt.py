from __future__ import annotations

import pytest

from larl.model_files import load_tokenizer
from larl.prompt import PromptTemplate, scenario_text
from tests.conftest import scene, vehicle


@pytest.fixture(scope="module")
def tokenizer():
    return load_tokenizer()


def _busy_scene():
    ego = vehicle(100.0, 1, vx=24.6, vid=0)
    return scene(ego, vehicle(137.0, 1, vx=22.2, vid=1), vehicle(80.0, 1, vx=26.0, vid=2),
                 vehicle(90.0, 0, vx=27.4, vid=3), vehicle(400.0, 2, vx=20.0, vid=4))


def test_scenario_text_lists_neighbours_and_missing_lanes():
    text = scenario_text(_busy_scene())
    assert text.splitlines() == [
        "ego: lane 1 of 3, 25 m/s",
        "same lane: front 32/22, rear 15/26",
        "left lane: front none, rear 5/27",
        "right lane: front none, rear none",
    ]
    edge = scenario_text(scene(vehicle(0.0, 0, vid=0), target_lane=1))
    assert "changing to lane 1" in edge and "left lane: does not exist" in edge


def test_informed_prompt_adds_front_ttcs_and_the_legal_actions(tokenizer):
    text = scenario_text(_busy_scene(), variant="informed")
    assert text.splitlines() == [
        "ego: lane 1 of 3, 25 m/s",
        "same lane: front 32/22, rear 15/26",
        "left lane: front none, rear 5/27",
        "right lane: front none, rear none",
        "legal now: 0, 1, 2",
    ]  # closing at 2.4 m/s on 32 m: TTC 13 s, above the 10-s limit
    close = scene(vehicle(0.0, 0, vx=25.0, vid=0), vehicle(25.0, 0, vx=20.0, vid=1))
    assert scenario_text(close, variant="informed").splitlines()[1:] == [
        "same lane: front 20/20 ttc 4, rear none", "left lane: does not exist", "right lane: front none, rear none",
        "legal now: 1, 2"]
    changing = scenario_text(scene(vehicle(0.0, 0, dy=1.5, vid=0), target_lane=1), variant="informed")
    assert changing.endswith("legal now: 0, 1 (1 continues the change, the other aborts it)")  # toward lane 1
    assert PromptTemplate.from_tokenizer(tokenizer, "informed").suffix(close).startswith("ego: lane 0 of 3")
    with pytest.raises(ValueError, match="unknown prompt variant 'long'"):
        scenario_text(close, variant="long")


def test_prompt_has_the_five_parts_and_a_constant_prefix(tokenizer):
    template = PromptTemplate.from_tokenizer(tokenizer)
    for part in ("Task Definition", "Traffic Preference", "Decision Cautions", "Available Actions",
                 "0 = left change, 1 = lane keep, 2 = right change", "Current Scenario"):
        assert part in template.prefix
    full = template.full(_busy_scene())
    assert full.startswith(template.prefix) and full == PromptTemplate.from_tokenizer(tokenizer).full(_busy_scene())
    assert full.startswith("<|im_start|>system") and full.endswith("<|im_start|>assistant\n")


def test_prefix_and_suffix_tokenize_separately_like_the_whole(tokenizer):
    """What makes the prefix key/value cache valid: no token spans the split."""
    template = PromptTemplate.from_tokenizer(tokenizer)
    state = _busy_scene()
    whole = tokenizer.encode(template.full(state))
    prefix = tokenizer.encode(template.prefix)
    suffix = tokenizer.encode(template.suffix(state))
    assert whole == prefix + suffix
    assert len(suffix) <= 70, f"scenario part grew to {len(suffix)} tokens"


def test_lean_tokenizer_matches_transformers(tokenizer):
    """Same chat text, token ids and right padding as the ``transformers`` tokenizer it replaces."""
    from transformers import AutoTokenizer

    from larl.model_files import tokenizer_dir

    reference = AutoTokenizer.from_pretrained(tokenizer_dir())
    messages = [{"role": "system", "content": "sys"}, {"role": "user", "content": "hello\nworld 12/30"}]
    for generation in (True, False):
        assert tokenizer.apply_chat_template(messages, add_generation_prompt=generation) == \
            reference.apply_chat_template(messages, tokenize=False, add_generation_prompt=generation)
    template = PromptTemplate.from_tokenizer(tokenizer)
    texts = [template.full(_busy_scene()), template.suffix(_busy_scene()), "ego: lane 0 of 4, 31 m/s"]
    for text in texts:
        assert tokenizer.encode(text) == reference(text, add_special_tokens=False)["input_ids"]
    ids, last = tokenizer.batch(texts[1:])
    reference.padding_side = "right"
    expected = reference(texts[1:], add_special_tokens=False, padding=True, return_tensors="pt")
    assert ids.tolist() == expected["input_ids"].tolist()
    assert last.tolist() == (expected["attention_mask"].sum(1) - 1).tolist()
