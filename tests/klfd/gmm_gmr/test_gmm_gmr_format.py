"""The GMM+GMR model file: every malformed file fails with
klfd.errors.ModelFormatError naming the file and the field."""

from __future__ import annotations

import json

import numpy as np
import pytest

import klfd
from klfd.errors import ModelFormatError, UserError


@pytest.fixture(scope="module")
def document() -> dict:
    t = np.linspace(0.0, 1.0, 40)
    demo = klfd.Demonstration(t, np.column_stack((np.cos(t), np.sin(t), t)))
    return klfd.GMMGMR(n_components=3).fit([demo, demo]).to_dict()


def write(tmp_path, content) -> str:
    path = tmp_path / "gmm_gmr.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def changed(document: dict, **fields) -> dict:
    copy = json.loads(json.dumps(document))
    for name, value in fields.items():
        if value is None:
            del copy[name]
        else:
            copy[name] = value
    return copy


def test_the_saved_document_loads(tmp_path, document):
    model = klfd.GMMGMR.load(write(tmp_path, document))
    assert model.means.shape == (3, 4)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda d: "{not json", "not a JSON model file"),
        (lambda d: [1, 2, 3], "top level"),
        (lambda d: changed(d, format="klfd.spd"), "'format'"),
        (lambda d: changed(d, version=2), "'version'"),
        (lambda d: changed(d, means=None), "'means' is missing"),
        (lambda d: changed(d, comment="hello"), "'comment' is not part"),
        (lambda d: changed(d, options={**d["options"], "colour": "red"}), "'options'.*unknown option 'colour'"),
        (lambda d: changed(d, options="fast"), "'options'"),
        (lambda d: changed(d, means=d["means"][:2]), "'means'.*shape"),
        (lambda d: changed(d, means=[[1, 2], [3]]), "'means'"),
        (lambda d: changed(d, priors=["a", "b", "c"]), "'priors'"),
        (lambda d: changed(d, priors=[0.5, 0.5, 0.5]), "'priors'.*summing to 1"),
        (lambda d: changed(d, covariances=(-np.array(d["covariances"])).tolist()), "'covariances'.*positive definite"),
        (lambda d: changed(d, aligned_times=d["aligned_times"][::-1]), "'aligned_times'.*increasing"),
        (lambda d: changed(d, aligned_times=d["aligned_times"][:-1]), "'aligned_times'.*shape"),
        (lambda d: changed(d, reference_index=2), "'reference_index'"),
        (lambda d: changed(d, n_iter=-1), "'n_iter'"),
        (lambda d: changed(d, converged="yes"), "'converged'"),
        (lambda d: changed(d, log_likelihoods=[0.0]), "'log_likelihoods'.*shape"),
    ],
)
def test_a_bad_file_names_the_file_and_the_field(tmp_path, document, edit, field):
    path = write(tmp_path, edit(document))
    with pytest.raises(ModelFormatError, match=field) as caught:
        klfd.GMMGMR.load(path)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)


def test_non_finite_numbers_are_rejected(tmp_path, document):
    means = np.array(document["means"])
    means[1, 2] = np.nan
    path = write(tmp_path, json.dumps(changed(document, means=means.tolist())))  # json writes NaN
    with pytest.raises(ModelFormatError, match=r"field 'means\[1\]\[2\]': NaN"):
        klfd.GMMGMR.load(path)


def test_a_model_format_error_is_a_user_error():
    assert issubclass(ModelFormatError, UserError) and issubclass(ModelFormatError, ValueError)
