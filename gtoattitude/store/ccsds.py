"""What every CCSDS message of the package shares: the object, the header, UTC epochs, the atomic write.

The messages are built as ``ccsds-ndm`` data classes (CCSDS NDM/XML 2.0.0 schemas: OEM and
OPM 2.0, CCSDS 502.0-B-3; AEM and APM 1.0, CCSDS 504.0-B-1) and serialised by its XML or KVN
writer (``write_message``): no message text is written by hand.  Frame EME2000, time
scale UTC, centre the Earth in every message of the package.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__

FRAME = "EME2000"
TIME_SYSTEM = "UTC"
CENTER = "EARTH"


@dataclass(frozen=True, slots=True)
class SpaceObject:
    """OBJECT_NAME and OBJECT_ID of a message: the satellite's name and its international designator.

    ``object_id`` is the COSPAR international designator (``YYYY-NNNP``, e.g. "1981-122A")
    recommended by CCSDS 502.0-B-3 for OBJECT_ID; "UNKNOWN" when the scenario gives none.
    """

    name: str
    object_id: str = "UNKNOWN"

    @classmethod
    def from_scenario(cls, tables) -> SpaceObject:
        """From a scenario's ``[scenario]`` record (``tables``: ``Scenario.records``): ``object_name`` (else
        ``name``) and ``object_id``."""
        table = tables.scenario
        return cls(table.object_name or table.name, table.object_id or "UNKNOWN")


def utc(epoch) -> str:
    """A UTC epoch as CCSDS ASCII time code A, microseconds: "1981-12-20T00:00:00.000000"."""
    return str(np.datetime_as_string(np.datetime64(epoch, "us"), unit="us"))


def header(comment=()):
    """The NDM header: creation date (UTC, now), originator, comment lines."""
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_common_2_0 as common

    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0, tzinfo=None).isoformat()
    return common.NdmHeader(comment=list(comment), creation_date=now, originator=f"gtoattitude {__version__}")


def write_message(path, message) -> Path:
    """Serialise a ``ccsds-ndm`` message and write it atomically (temporary file, then rename).

    XML (NDM/XML 2.0.0) when ``path`` ends in ``.xml``, else KVN (keyword = value), which
    ccsds-ndm writes some 9 times faster (an OEM of 2000 states: 0.14 s against 1.2 s, after
    the 3 s its first message of a process spends in imports).
    """
    from .paths import write_text_atomic

    if Path(path).suffix.lower() == ".xml":
        from ccsds_ndm.ndm_xml_io import NdmXmlIo

        return write_text_atomic(path, NdmXmlIo().to_string(message))
    from ccsds_ndm.ndm_kvn_io import NdmKvnIo

    return write_text_atomic(path, NdmKvnIo().to_string(message))
