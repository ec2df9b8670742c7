"""Issue 39, item 4: the experiment configs moved from assets/experiments/ into folders by kind.

Text written before the move (the old RESULTS and PROTOCOL sections, and the records under
docs/results/: provenance tables and logs of runs already made) names the old paths. `moved`
gives a path or a text as it reads after the move, so that those records stay readable and the
verbatim check compares like with like.
"""
import re

# (old prefix, folder), in assets/experiments/
RULES = [
    (r"protocol_v3_", "protocol_v3"),
    (r"protocol_c1", "protocol_v2"),
    (r"pilot_", "pilots"),
    (r"ablation_", "ablations"),
    (r"t_map_1_v2_first_look", "first_looks"),
    (r"t_map_1\.ron", "examples"),
]
# Placeholders the move made ambiguous, rewritten by hand on the study pages.
PLACEHOLDERS = [
    ("assets/experiments/NAME.ron", "assets/experiments/{protocol_v2,ablations}/NAME.ron"),
    ("assets/experiments/ABLATION.ron", "assets/experiments/ablations/ABLATION.ron"),
]


def moved(text):
    """`text` with every pre-move config path written as it is now."""
    for old, new in PLACEHOLDERS:
        text = text.replace(old, new)
    for prefix, folder in RULES:
        text = re.sub(r"assets/experiments/(" + prefix + ")", "assets/experiments/" + folder + r"/\1", text)
    return text
