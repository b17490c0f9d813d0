"""``wbimp reproduce``: regenerate the paper's results and say which claims held.

Fig. 4 on the 3-DOF robot; pole maps of Rollin' Justin at two postures; the
experiments E1-E3 with and without compensation, on the ideal and the type (1,2)
platform; beyond the paper, Justin's maps on platforms of finite bandwidth.
Everything lands in one directory with an index.html.

- manifest: what runs, as scenario and sweep files of diagrams/ (MANIFEST);
- shipped: those files as the studies read them;
- claims: the claims, as functions of the results;
- maps, experiments: the studies;
- page: index.html from templates/index.html;
- run: the driver, :func:`reproduce`.
"""

from wbimp_drake.studies.reproduce.manifest import MANIFEST, Manifest
from wbimp_drake.studies.reproduce.run import reproduce

__all__ = ["MANIFEST", "Manifest", "reproduce"]
