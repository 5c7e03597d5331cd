"""Read gtoattitude's OEM, OPM and AEM with Orekit and print what it finds as JSON (run by test_orekit_reader.py).

A script, run in its own process: the Java VM that orekit-jpype starts then never shares a
process with the suite's forked workers.  Usage:

    python orekit_read.py DATA_FOLDER OEM OPM AEM EPOCHS.json

EPOCHS.json lists UTC epochs (ISO); the output holds Orekit's OEM position and velocity there
(m, m/s, EME2000), the message's own states, the OPM's maneuver count and each AEM segment's
last body z axis in EME2000.  The Earth of the messages' CENTER_NAME is a body at the origin of
GCRF (Orekit would otherwise look for JPL ephemerides, which these messages do not need).
"""

import json
import sys


def main(data, oem_path, opm_path, aem_path, epochs_path) -> dict:
    import orekit_jpype

    orekit_jpype.initVM()
    from jpype import JImplements, JOverride
    from orekit_jpype.pyhelpers import setup_orekit_data

    setup_orekit_data(filenames=data, from_pip_library=False)
    from org.hipparchus.geometry.euclidean.threed import Vector3D
    from org.orekit.bodies import CelestialBodyFactory
    from org.orekit.data import DataSource
    from org.orekit.files.ccsds.ndm import ParserBuilder
    from org.orekit.frames import FramesFactory
    from org.orekit.time import AbsoluteDate, TimeScalesFactory
    from org.orekit.utils import PVCoordinates, TimeStampedPVCoordinates

    @JImplements("org.orekit.bodies.CelestialBody")
    class Earth:
        @JOverride
        def getInertiallyOrientedFrame(self):
            return FramesFactory.getGCRF()

        @JOverride
        def getBodyOrientedFrame(self):
            return FramesFactory.getGCRF()

        @JOverride
        def getName(self):
            return "Earth"

        @JOverride
        def getGM(self):
            return 3.986004418e14

        @JOverride
        def getPVCoordinates(self, date, frame):
            to = FramesFactory.getGCRF().getTransformTo(frame, date)
            return TimeStampedPVCoordinates(date, to.transformPVCoordinates(PVCoordinates.ZERO))

        @JOverride
        def getPosition(self, date, frame):
            return self.getPVCoordinates(date, frame).getPosition()

    @JImplements("org.orekit.bodies.CelestialBodyLoader")
    class Loader:
        @JOverride
        def loadCelestialBody(self, name):
            return Earth()

    CelestialBodyFactory.addCelestialBodyLoader(CelestialBodyFactory.EARTH, Loader())
    builder = ParserBuilder().withMu(3.986004418e14)
    utc, eme2000 = TimeScalesFactory.getUTC(), FramesFactory.getEME2000()

    def vector(v):
        return [v.getX(), v.getY(), v.getZ()]

    oem = builder.buildOemParser().parseMessage(DataSource(oem_path))
    segment = oem.getSegments().get(0)
    object_id = str(segment.getMetadata().getObjectID())
    propagator = oem.getSatellites().get(object_id).getPropagator()
    out = {"object_id": object_id, "interpolated": [], "nodes": []}
    for epoch in json.load(open(epochs_path)):
        pv = propagator.getPVCoordinates(AbsoluteDate(epoch, utc), eme2000)
        out["interpolated"].append([vector(pv.getPosition()), vector(pv.getVelocity())])
    coordinates = segment.getCoordinates()
    for j in (0, 1, 100, coordinates.size() - 1):
        c = coordinates.get(j)
        pv = propagator.getPVCoordinates(c.getDate(), eme2000)
        out["nodes"].append([str(c.getDate().toString(utc)), vector(pv.getPosition()), vector(pv.getVelocity())])
    opm = builder.buildOpmParser().parseMessage(DataSource(opm_path))
    out["maneuvers"] = int(opm.getSegments().get(0).getData().getManeuvers().size())
    aem = builder.buildAemParser().parseMessage(DataSource(aem_path))
    out["aem"] = []
    for k in range(aem.getSegments().size()):
        seg = aem.getSegments().get(k)
        states = seg.getData().getAngularCoordinates()
        z = states.get(states.size() - 1).getRotation().applyInverseTo(Vector3D.PLUS_K)
        out["aem"].append([str(seg.getMetadata().getAttitudeType()), vector(z)])
    return out


if __name__ == "__main__":
    print(json.dumps(main(*sys.argv[1:6])))
