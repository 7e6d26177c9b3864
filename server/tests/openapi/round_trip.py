"""One submit -> status -> stats round trip through a client generated from the served document
(openapi-python-client), against a live server: the document is complete enough to use.

Usage: round_trip.py CLIENT_PARENT_DIR BASE_URL SUBMITTER_TOKEN SCENE.json
(CLIENT_PARENT_DIR holds the generated package `grainfrac_client`).
"""

import json
import sys

sys.path.insert(0, sys.argv[1])
base, token, scene_path = sys.argv[2], sys.argv[3], sys.argv[4]

from grainfrac_client import AuthenticatedClient  # noqa: E402
from grainfrac_client.api.results import stats_handler  # noqa: E402
from grainfrac_client.api.sweeps import status, submit  # noqa: E402
from grainfrac_client.models import ErrorBody, SweepCreated, SweepRequest, SweepStatus, StatsResponse  # noqa: E402

with open(scene_path) as f:
    scene = json.load(f)
client = AuthenticatedClient(base_url=base, token=token, raise_on_unexpected_status=True)
request = SweepRequest.from_dict(
    {
        "name": "openapi round trip",
        "scene": scene,
        "realizations": 2,
        "seed": 7,
        "axes": [{"path": "boundaries.interphase.tensile_strength_mpa", "values": [4.0, 6.0]}],
    }
)
created = submit.sync(client=client, body=request)
assert isinstance(created, SweepCreated), created
assert (created.points, created.jobs) == (2, 4), created

got = status.sync(client=client, id=created.id)
assert isinstance(got, SweepStatus), got
assert got.name == "openapi round trip" and got.counts.queued == 4, got

stats = stats_handler.sync(client=client, id=created.id)
assert isinstance(stats, StatsResponse), stats
assert stats.sweep == created.id and len(stats.points) == 2, stats

# An error comes back as the envelope the document describes.
missing = status.sync(client=client, id=created.id + 1000)
assert isinstance(missing, ErrorBody) and missing.error.code == "not_found", missing

# And without the token, the 401 the document declares.
anonymous = AuthenticatedClient(base_url=base, token="wrong", raise_on_unexpected_status=True)
refused = status.sync(client=anonymous, id=created.id)
assert isinstance(refused, ErrorBody) and refused.error.code == "unauthorized", refused
print(f"round trip: sweep {created.id}, {created.points} points, {created.jobs} jobs; status and stats read back")
