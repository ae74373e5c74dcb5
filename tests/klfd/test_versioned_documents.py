"""Every file format's header is checked one way: the message names the
file and the field, with the error type the reader asks for."""

import pytest

from klfd.errors import ModelFormatError, UserError
from klfd.versioned_documents import check_header


def test_a_matching_header_passes_the_document_through():
    document = {"format": "klfd.spd", "version": 1, "means": []}
    assert check_header(document, "m.json", "klfd.spd", 1) is document


@pytest.mark.parametrize("document, field", [
    ([1, 2], "JSON object"),
    ({"format": "klfd.gmm_gmr", "version": 1}, "field 'format'"),
    ({"format": "klfd.spd", "version": 2}, "field 'version': unknown version 2"),
    ({"format": "klfd.spd"}, "field 'version'"),
])
def test_a_wrong_header_names_the_file_and_the_field(document, field):
    with pytest.raises(ModelFormatError, match=field) as caught:
        check_header(document, "runs/x/model.json", "klfd.spd", 1)
    assert str(caught.value).startswith("runs/x/model.json: ")


def test_the_reader_chooses_the_error_type():
    with pytest.raises(UserError):
        check_header({}, "demo.json", "klfd.letters.demonstration", 1, error=UserError)
