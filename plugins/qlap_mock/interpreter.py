"""A deterministic reading of an utterance in its physical context: gate, confidence and shift.

This stands in for the paper's two language models (LM_att, LM_pref) without a network. It
really reads the words, in four steps:

1. Tokenise and split into clauses; spot *cues* (avoid, stay in, don't mind, slow down, ...)
   from a small generic English lexicon, with negation ("don't get closer" = keep away).
2. Spot *referents*: the words the scenario gives for each feature (``FeatureSpec.words``), the
   feature's own name, and, for features without words, words only its description uses.
   Nothing here knows any domain's feature names.
3. Pair each referent with its nearest cue; the cue decides the direction of μ.
4. Ground cues that name no feature ("Be careful.", "Steer clear of the coin.") in ΔΦ, as the
   paper's LM does: the hazard the correction moved furthest away from. Without ΔΦ (the
   No-Context baseline) vague words can only be spread thinly over every hazard.

Confidence and the size of μ grow with *specificity*, s = 0.6·(how precisely the feature is
named) + 0.4·(how strong the cue is), so the paper's six utterances come out in its order.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from qlap_cli.api import FeatureSpec

# Output scale: the paper's LM_pref prompt asks for mu between 0 and 6.
MU_MIN, MU_MAX = 1.0, 6.0
CONF_MIN, CONF_MAX = 0.3, 0.9
UNATTENDED_CONFIDENCE = 0.2  # "be conservative" about features the words do not touch
NO_INTENT_CONFIDENCE = 0.1
# Relative size below which a feature change counts as noise (ΔΦ are sums over a window).
SIGNIFICANT = 0.1
ABS_SIGNIFICANT = 1e-3
# Confidence factor for a reason to doubt a reading: words and correction point opposite ways,
# a direction that is only guessed, or two hazards the vague words could mean.
DOUBT = 0.85

# How precisely a referent names a feature (the "0.6" part of specificity).
REF_NAME, REF_WORD, REF_DESCRIPTION = 1.0, 0.9, 0.75
REF_CATEGORY, REF_UNKNOWN, REF_DEICTIC, REF_NONE = 0.5, 0.4, 0.3, 0.0

# Cue kinds. The sign each gives μ is decided in _direction.
AVOID, KEEP, DECREASE, INDIFF, APPROACH, COLLIDE, CHANGE = (
    "avoid",
    "keep",
    "decrease",
    "indifferent",
    "approach",
    "collide",
    "change",
)
BARE_STRENGTH = 0.2  # a feature named with no cue at all ("Cones!")

# (kind, strength, phrases). The longest phrase wins, so "stay away" beats "stay".
_CUES: tuple[tuple[str, float, tuple[str, ...]], ...] = (
    (AVOID, 1.0, (
        "avoid", "stay away", "keep away", "get away", "move away", "go away", "back away",
        "pull away", "steer away", "veer away", "away from", "away", "steer clear",
        "stay clear", "keep clear", "clear of", "keep your distance", "keep distance",
        "keep a distance", "keep a safe distance", "give room", "give it room", "give space",
        "give it space", "more room", "more space", "back off", "dodge", "evade", "keep off",
        "stay off", "go around", "further from", "farther from", "far from", "further away",
        "farther away",
    )),
    (AVOID, 0.7, (
        "watch out", "look out", "watch", "watch it", "heads up", "mind", "worried",
        "danger", "dangerous", "unsafe", "risky", "beware", "be wary", "wary", "be aware",
    )),
    (AVOID, 0.4, (
        "careful", "carefully", "be careful", "caution", "cautious", "cautiously", "easy",
        "gently", "safe", "safely", "safer", "stop", "hey", "oh no", "uh oh", "oops",
    )),
    (KEEP, 0.8, (
        "stay in", "stay on", "stay within", "stay inside", "keep in", "keep to", "keep on",
        "keep within", "stick to", "stick with", "stay centered", "keep centered", "stay",
        "keep", "maintain", "hold", "follow", "obey", "respect", "more", "prioritize",
        "focus on", "care about", "pay attention to", "watch your", "mind your", "important",
    )),
    (DECREASE, 0.8, ("less", "fewer", "ignore", "relax", "loosen", "care less", "stop caring")),
    (INDIFF, 0.8, (
        "do not mind", "not mind", "never mind", "do not care", "not care", "does not matter",
        "not matter", "not worried", "not worry", "do not worry", "no worries",
        "not a problem", "no problem", "not concerned", "not an issue", "no issue", "no need",
        "fine", "ok", "okay", "alright", "all right", "acceptable", "whatever",
        "no big deal", "not a big deal", "not important",
    )),
    (APPROACH, 0.8, (
        "closer", "get close", "go close", "come close", "go near", "get near", "nearer",
        "toward", "towards", "approach", "hug", "go through", "drive through", "through",
        "into", "head for", "head to", "go to", "move to",
    )),
    # Nobody asks to hit things: "you hit it", "don't hit it", "don't get so close" all mean
    # keep away, so negation does not flip these.
    (COLLIDE, 1.0, (
        "hit", "crash", "bump", "collide", "touch", "scrape", "clip", "run into",
        "drive into", "knock", "too close", "so close", "not so close",
    )),
    (CHANGE, 0.6, (
        "slow down", "speed up", "slower", "faster", "slow", "hurry", "hurry up", "reduce",
        "lower", "raise", "lift", "higher", "up", "down", "left", "right", "forward",
        "backward", "back", "over", "move over", "move", "shift", "turn", "swerve", "brake",
        "accelerate", "adjust", "change",
    )),
)  # fmt: skip
# Exclamations ("AHH!", "whoa", "yikes") are weak, untargeted alarm.
_INTERJECTION = re.compile(r"a+h+|a+r*g+h+|who+a+|wo+a+h*|yikes|e+k+|ouch|eep")
_INTERJECTION_STRENGTH = 0.4

# What a negation does to the cue after it ("don't get closer" = keep away).
_NEGATED = {
    AVOID: (INDIFF, 0.7),
    KEEP: (DECREASE, 0.7),
    INDIFF: (AVOID, 0.7),
    DECREASE: (KEEP, 0.7),
    APPROACH: (AVOID, 1.0),
}
_NEGATIONS = frozenset({"not", "never", "no", "without"})
_NEGATION_WINDOW = 3


def _stem(token: str) -> str:
    """Crude suffix stripping so "cones"/"cone" and "swerving"/"swerve" meet.

    Every word list and every utterance goes through it, so stems only need to be consistent.
    """
    if len(token) >= 7 and token.endswith("ing"):
        token = token[:-3]
    elif len(token) >= 6 and token.endswith("ed"):
        token = token[:-2]
    elif len(token) >= 4 and token.endswith("s") and not token.endswith(("ss", "us", "is")):
        token = token[:-1]
    if len(token) >= 5 and token.endswith("e"):
        token = token[:-1]
    return token


def _stems(words: str) -> frozenset[str]:
    return frozenset(_stem(w) for w in words.split())


# Words that point at something without naming it.
_DEICTIC = _stems("thing things that this it there here those these them they stuff something one")
_ANAPHORA = _stems("it them that those this these they one")
_CATEGORY = _stems("obstacle obstacles object objects hazard hazards barrier obstruction item")
_CLAUSE_BREAKS = frozenset("but though although however except yet".split())
_STOPWORDS = _stems(
    """a an the i me my mine you your yours we us our he she his her is am are was were be been
    being do does did have has had get got go going gonna let please just really very too so now
    again then than if and or as of for from to in on at by with about around what wow oh uh um
    hmm yes yeah sure think know see look out off up all some any much many bit little lot way
    can could should would will must might may want need try make drive driving robot arm
    there here when where how why while"""
)
# Words every description uses; they say nothing about which feature is meant.
_GENERIC_DESCRIPTION = _stems(
    """feature features value values weight weights reward higher lower farther further closer
    gives give maximum minimum when how well decrease decreases decreasing increase increases
    increasing approaches distance clearance proximity adherence margin nominal penalty safe
    safety far close near very gets would make beyond within exactly deviates optimal proper
    perfectly quadratically parabolically matches falling falls towards toward every either side
    while other desirability alignment"""
)
_MIN_NAME_WORD, _MIN_DESCRIPTION_WORD = 3, 4


_APOSTROPHES = re.compile(r"[\u2018\u2019\u02bc`´]")
_CONTRACTIONS = (
    (re.compile(r"\bwon't\b"), "will not"),
    (re.compile(r"\bcan't\b"), "can not"),
    (re.compile(r"n't\b"), " not"),
    (re.compile(r"'(s|re|m|ll|ve|d)\b"), ""),
)
_SPLITTERS = re.compile(r"[-_/]")
_TOKEN = re.compile(r"[a-z0-9]+|[.,;:!?]+")
_BARE_CONTRACTIONS = {
    "dont": ("do", "not"),
    "doesnt": ("does", "not"),
    "didnt": ("did", "not"),
    "cant": ("can", "not"),
    "isnt": ("is", "not"),
    "arent": ("are", "not"),
}


@dataclass(frozen=True)
class _Token:
    raw: str
    stem: str
    clause: int


def _tokens(text: str) -> tuple[_Token, ...]:
    text = _APOSTROPHES.sub("'", text.lower())
    for pattern, repl in _CONTRACTIONS:
        text = pattern.sub(repl, text)
    text = _SPLITTERS.sub(" ", text).replace("'", "")
    out: list[_Token] = []
    clause = 0
    for match in _TOKEN.finditer(text):
        word = match.group()
        if not word[0].isalnum() or word in _CLAUSE_BREAKS:
            clause += 1
            continue
        for part in _BARE_CONTRACTIONS.get(word, (word,)):
            out.append(_Token(part, _stem(part), clause))
    return tuple(out)


def _phrase_stems(phrase: str) -> tuple[str, ...]:
    return tuple(t.stem for t in _tokens(phrase))


# A phrase table maps a first stem to (stems, payload) entries, longest first.
_Table = dict[str, list[tuple[tuple[str, ...], Any]]]


def _table(entries: dict[tuple[str, ...], Any]) -> _Table:
    table: _Table = {}
    for stems, payload in entries.items():
        table.setdefault(stems[0], []).append((stems, payload))
    for options in table.values():
        options.sort(key=lambda item: -len(item[0]))
    return table


@dataclass(frozen=True)
class _Match:
    start: int
    end: int  # exclusive
    clause: int
    payload: Any


def _scan(tokens: Sequence[_Token], table: _Table) -> list[_Match]:
    """Greedy left-to-right longest match of the table's phrases, within one clause."""
    out: list[_Match] = []
    i, n = 0, len(tokens)
    while i < n:
        for stems, payload in table.get(tokens[i].stem, ()):
            end = i + len(stems)
            if (
                end <= n
                and tokens[end - 1].clause == tokens[i].clause
                and all(tokens[i + j].stem == s for j, s in enumerate(stems))
            ):
                out.append(_Match(i, end, tokens[i].clause, payload))
                i = end
                break
        else:
            i += 1
    return out


def _build_cue_table() -> _Table:
    entries: dict[tuple[str, ...], Any] = {}
    for kind, strength, phrases in _CUES:
        for phrase in phrases:
            entries[_phrase_stems(phrase)] = (kind, strength)
    return _table(entries)


_CUE_TABLE = _build_cue_table()
_CUE_STEMS = frozenset(s for options in _CUE_TABLE.values() for stems, _ in options for s in stems)
_CHANGE_STEMS = frozenset(
    s
    for options in _CUE_TABLE.values()
    for stems, (kind, _) in options
    if kind == CHANGE
    for s in stems
)
_KNOWN_STEMS = _STOPWORDS | _DEICTIC | _CATEGORY | _NEGATIONS | _CUE_STEMS


@dataclass(frozen=True)
class Lexicon:
    """The referent phrases of one feature set: stems → ((feature index, tier), ...)."""

    table: _Table
    hazards: tuple[int, ...]


@lru_cache(maxsize=64)
def build_lexicon(features: tuple[FeatureSpec, ...]) -> Lexicon:
    """Referent phrases from the features' own metadata, normalised once per feature set.

    Tiers: a feature's ``words`` (REF_WORD); tokens of its name that no other feature's name
    shares (REF_NAME: "cone" in cone_distance is the most direct way to say it); and, only for a
    feature with no ``words``, description words no other description uses (REF_DESCRIPTION).
    """
    best: dict[tuple[str, ...], dict[int, float]] = {}

    def add(stems: tuple[str, ...], index: int, tier: float) -> None:
        if stems:
            slot = best.setdefault(stems, {})
            slot[index] = max(slot.get(index, 0.0), tier)

    def content(text: str, banned: frozenset[str], shortest: int) -> set[str]:
        return {
            t.stem
            for t in _tokens(text)
            if len(t.raw) >= shortest and t.raw.isalpha() and t.stem not in banned
        }

    name_banned = _KNOWN_STEMS | _GENERIC_DESCRIPTION
    # Cue words may not name a feature from its description ("away" would make every vague
    # avoidance explicit), except change words like "faster" that describe a feature.
    desc_banned = (_KNOWN_STEMS - _CHANGE_STEMS) | _GENERIC_DESCRIPTION
    names = [content(f.name, name_banned, _MIN_NAME_WORD) for f in features]
    descriptions = [content(f.description, desc_banned, _MIN_DESCRIPTION_WORD) for f in features]
    for i, feature in enumerate(features):
        for word in feature.words:
            add(_phrase_stems(word), i, REF_WORD)
        others = set().union(*(n for j, n in enumerate(names) if j != i))
        for stem in names[i] - others:
            add((stem,), i, REF_NAME)
        if not feature.words:
            others = set().union(*(d for j, d in enumerate(descriptions) if j != i))
            for stem in descriptions[i] - others - names[i]:
                add((stem,), i, REF_DESCRIPTION)
    entries = {stems: tuple(sorted(tiers.items())) for stems, tiers in best.items()}
    hazards = tuple(i for i, f in enumerate(features) if f.hazard)
    return Lexicon(_table(entries), hazards)


@dataclass(frozen=True)
class _Cue:
    start: int
    end: int
    clause: int
    kind: str
    strength: float
    words: str


@dataclass(frozen=True)
class _Referent:
    start: int
    clause: int
    features: tuple[tuple[int, float], ...]  # (feature index, tier)
    words: str


@dataclass(frozen=True)
class _Vague:
    """A cue that names no feature, with how precisely its clause points at something."""

    cue: _Cue
    ref: float
    ref_words: str


@dataclass(frozen=True)
class _Parse:
    """The ΔΦ-independent part of a reading, cached per (utterance, feature set)."""

    explicit: tuple[tuple[_Referent, _Cue | None], ...]
    vague: tuple[_Vague, ...]
    ignored: tuple[_Cue, ...]
    anything: bool  # any cue or referent at all


def _text(tokens: Sequence[_Token], start: int, end: int) -> str:
    return " ".join(t.raw for t in tokens[start:end])


def _cues(tokens: Sequence[_Token]) -> list[_Cue]:
    matches = _scan(tokens, _CUE_TABLE)
    covered = {i for m in matches for i in range(m.start, m.end)}
    cues = []
    for m in matches:
        kind, strength = m.payload
        negated = any(
            tokens[j].stem in _NEGATIONS and j not in covered and tokens[j].clause == m.clause
            for j in range(max(0, m.start - _NEGATION_WINDOW), m.start)
        )
        if negated and kind in _NEGATED:
            kind, strength = _NEGATED[kind]
        cues.append(_Cue(m.start, m.end, m.clause, kind, strength, _text(tokens, m.start, m.end)))
    for i, t in enumerate(tokens):
        if i not in covered and _INTERJECTION.fullmatch(t.raw):
            cues.append(_Cue(i, i + 1, t.clause, AVOID, _INTERJECTION_STRENGTH, t.raw))
    return sorted(cues, key=lambda c: c.start)


def _pick_cue(ref: _Referent, cues: Sequence[_Cue]) -> _Cue | None:
    """The cue a referent belongs to: nearest before it in its clause, else after it; else an
    alarm in a neighbouring clause ("Careful! The cone.")."""
    same = [c for c in cues if c.clause == ref.clause]
    before = [c for c in same if c.start <= ref.start]
    if before:
        return max(before, key=lambda c: c.start)
    if same:
        return min(same, key=lambda c: c.start)
    alarms = [c for c in cues if c.kind in (AVOID, COLLIDE)]
    return min(alarms, key=lambda c: abs(c.start - ref.start)) if alarms else None


@lru_cache(maxsize=1024)
def _parse(utterance: str, features: tuple[FeatureSpec, ...]) -> _Parse:
    tokens = _tokens(utterance)
    lexicon = build_lexicon(features)
    cues = _cues(tokens)
    matches = _scan(tokens, lexicon.table)
    referents: list[_Referent] = []
    for k, m in enumerate(matches):
        if k and matches[k - 1].end == m.start and matches[k - 1].clause == m.clause:
            # "the green block": the modifier picks the feature, the head noun adds nothing.
            first = referents.pop()
            words = _text(tokens, first.start, m.end)
            referents.append(_Referent(first.start, first.clause, first.features, words))
        else:
            words = _text(tokens, m.start, m.end)
            referents.append(_Referent(m.start, m.clause, m.payload, words))
    explicit = [(r, _pick_cue(r, cues)) for r in referents]
    used = {c for _, c in explicit if c is not None}
    covered = {i for m in [*matches, *cues] for i in range(m.start, m.end)}
    ref_clauses = {r.clause for r in referents}

    vague: list[_Vague] = []
    ignored: list[_Cue] = []
    for cue in cues:
        if cue in used:
            continue
        clause = [
            (i, t) for i, t in enumerate(tokens) if t.clause == cue.clause and i not in covered
        ]
        pointers = [t for _, t in clause if t.stem in _ANAPHORA]
        earlier = [r for r in referents if r.clause < cue.clause]
        if pointers and earlier and cue.kind != CHANGE:
            # "Puddles. Don't worry about them.": the pronoun is the last-named feature.
            last = max(r.clause for r in earlier)
            explicit.extend((r, cue) for r in earlier if r.clause == last)
        elif cue.clause in ref_clauses or cue.kind not in (AVOID, COLLIDE, CHANGE):
            # Named features explain this clause; a "fine" or "stay" with nothing named has
            # nothing to act on.
            ignored.append(cue)
        else:
            vague.append(_vague(cue, [t for _, t in clause]))
    return _Parse(tuple(explicit), tuple(vague), tuple(ignored), bool(cues or referents))


def _vague(cue: _Cue, rest: Sequence[_Token]) -> _Vague:
    """How precisely the words around an unnamed cue point at something."""
    for tier, test in (
        (REF_CATEGORY, lambda t: t.stem in _CATEGORY),
        # "the coin": a thing this feature set has no word for.
        (REF_UNKNOWN, lambda t: t.stem not in _KNOWN_STEMS and t.raw.isalpha() and len(t.raw) > 2),
        (REF_DEICTIC, lambda t: t.stem in _DEICTIC),
    ):
        hits = [t.raw for t in rest if test(t)]
        if hits:
            return _Vague(cue, tier, " ".join(hits))
    return _Vague(cue, REF_NONE, "")


@dataclass(frozen=True)
class Reading:
    """Gate, confidence and shift per feature, with a short reason for each attended one."""

    gate: tuple[float, ...]
    confidence: tuple[float, ...]
    mu: tuple[float, ...]
    reasons: tuple[str, ...]  # "" for unattended features
    summary: str


def specificity(ref: float, strength: float) -> float:
    """How precisely words specify a change: 0.6·referent precision + 0.4·cue strength."""
    return 0.6 * ref + 0.4 * strength


def _confidence(s: float) -> float:
    return CONF_MIN + (CONF_MAX - CONF_MIN) * s


def _magnitude(s: float) -> float:
    return MU_MIN + (MU_MAX - MU_MIN) * s


def _significant(dphi: Sequence[float] | None) -> tuple[float, ...] | None:
    """ΔΦ with noise-sized entries zeroed, or None when there is no (finite) context."""
    if dphi is None or not any(math.isfinite(x) for x in dphi):
        return None
    values = [x if math.isfinite(x) else 0.0 for x in dphi]
    scale = max((abs(x) for x in values), default=0.0)
    floor = max(ABS_SIGNIFICANT, SIGNIFICANT * scale)
    return tuple(x if abs(x) >= floor else 0.0 for x in values)


def _direction(kind: str, hazard: bool, change: float | None) -> tuple[float, bool]:
    """Sign of μ for a named feature, and whether the sign is only a guess.

    Positive means "more of this feature" (for a hazard: keep further away).
    """
    if kind in (INDIFF, DECREASE):
        return -1.0, False
    if kind == APPROACH:
        return (-1.0 if hazard else 1.0), False
    if kind == CHANGE:
        # "Slow down" says speed matters, not which way its weight should go: ΔΦ does.
        if change:
            return math.copysign(1.0, change), False
        return 1.0, True
    return 1.0, False


@lru_cache(maxsize=4096)
def interpret(
    utterance: str,
    features: tuple[FeatureSpec, ...],
    dphi: tuple[float, ...] | None,
) -> Reading:
    """Read ``utterance`` about ``features`` given the correction's feature change ``dphi``.

    ``dphi`` is None when the physical context is withheld (No-Context baseline).
    """
    d = len(features)
    if dphi is not None and len(dphi) != d:
        raise ValueError(f"dphi has {len(dphi)} values but there are {d} features")
    parse = _parse(utterance, features)
    lexicon = build_lexicon(features)
    change = _significant(dphi)
    gate = [0.0] * d
    conf = [UNATTENDED_CONFIDENCE if parse.anything else NO_INTENT_CONFIDENCE] * d
    mu = [0.0] * d
    reasons = [""] * d
    explicit: set[int] = set()

    def attend(i: int, confidence: float, shift: float, reason: str) -> None:
        gate[i] = 1.0
        conf[i] = round(min(max(confidence, 0.0), 1.0), 4)
        mu[i] = round(shift, 4)
        reasons[i] = reason

    # Later words override earlier ones ("ignore the puddle... no, avoid it").
    for ref, cue in parse.explicit:
        kind, strength = (cue.kind, cue.strength) if cue else (KEEP, BARE_STRENGTH)
        if kind == COLLIDE:
            kind = AVOID
        for i, tier in ref.features:
            delta = change[i] if change is not None else None
            sign, guessed = _direction(kind, features[i].hazard, delta)
            s = specificity(tier, strength)
            c = _confidence(s) * (DOUBT if guessed else 1.0)
            said = f" with '{cue.words}'" if cue else ""
            way = "raise" if sign > 0 else "lower"
            reason = f"explicit mention of '{ref.words}'{said}: {way} {features[i].name}"
            if guessed:
                reason += " (direction guessed)"
            if delta and math.copysign(1.0, delta) != sign:
                c *= DOUBT
                reason += f"; the correction moved it the other way ({delta:+.2f})"
            attend(i, c, sign * _magnitude(s), reason)
            explicit.add(i)

    for v in parse.vague:
        s = specificity(v.ref, v.cue.strength)
        said = f"'{v.cue.words}'" + (f" ('{v.ref_words}')" if v.ref_words else "")
        for i, c, shift, reason in _ground(v, s, said, change, lexicon.hazards, features):
            if i not in explicit and (not gate[i] or abs(shift) > abs(mu[i])):
                attend(i, c, shift, reason)

    attended = [r for r in reasons if r]
    if not parse.anything:
        summary = f"no recognisable intent in {utterance.strip()!r}: nothing attended"
    elif attended:
        summary = "; ".join(dict.fromkeys(attended))
    elif parse.ignored:
        words = ", ".join(f"'{c.words}'" for c in parse.ignored)
        summary = f"{words} names no feature: nothing to change"
    else:
        summary = "vague words and nothing to ground them in: nothing attended"
    return Reading(tuple(gate), tuple(conf), tuple(mu), tuple(reasons), summary)


def _ground(
    v: _Vague,
    s: float,
    said: str,
    change: tuple[float, ...] | None,
    hazards: tuple[int, ...],
    features: tuple[FeatureSpec, ...],
) -> list[tuple[int, float, float, str]]:
    """Attach a cue that names no feature to features, using the correction."""
    if change is None:
        if v.cue.kind == CHANGE:
            return []  # "Go left" without the motion that went with it means nothing
        # No-Context: every hazard might be meant; stay unsure and gentle.
        reason = f"no physical context: vague {said} spread over all hazards"
        return [(i, 0.15 + 0.3 * s, 0.5 * _magnitude(s), reason) for i in hazards]
    raised = [i for i in hazards if change[i] > 0]
    if raised:
        top = max(change[i] for i in raised)
        chosen = [i for i in raised if change[i] >= 0.5 * top]
        # Two hazards moved away from: the words fit both, less surely.
        clarity = 1.0 if len(chosen) == 1 else DOUBT
        names = ", ".join(f"{features[i].name} ({change[i]:+.2f})" for i in chosen)
        reason = f"vague {said} grounded in largest positive ΔΦ: {names}"
        return [
            (i, _confidence(s) * clarity, _magnitude(s) * change[i] / top, reason) for i in chosen
        ]
    others = [i for i in range(len(features)) if change[i] > 0]
    if not others:
        return []
    i = max(others, key=lambda j: change[j])
    reason = (
        f"no hazard increased; vague {said} weakly grounded in largest positive ΔΦ: "
        f"{features[i].name} ({change[i]:+.2f})"
    )
    return [(i, 0.25, MU_MIN, reason)]


def clear_caches() -> None:
    """Forget cached readings (not lexicons), e.g. to time or test a first reading."""
    interpret.cache_clear()
    _parse.cache_clear()
