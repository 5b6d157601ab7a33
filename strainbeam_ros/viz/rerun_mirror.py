"""Mirror of the simulation into rerun (https://rerun.io), rerun-sdk 0.41.

``rerun`` is imported lazily, when a mirror is created: the solver, the
CLI and ``wing_node`` with ``rerun_mode: off`` never need it (pip install
``rerun-sdk==0.41.*``, or ``pip install .[rerun]``).

Recording: application id ``app_id`` (default ``strainbeam_ros``), the
recording named after the model (its file name, e.g. ``hale_wing``).
Entities (timeline ``sim_time``, simulated seconds; logged once per node
tick, never per solver substep; body frame, metres):

``/world``              static ``ViewCoordinates`` RIGHT_HAND_Z_UP (REP-103:
                        x forward, y left, z up) in the node's ``frame_id``
``/world/surface``      ``Mesh3D``: the wing as a ribbon of each section's
                        ``chord`` along the reference line (leading edge
                        toward the node's +w_y, the line ``reference_axis``
                        of the chord behind it), turned with every node's
                        frame, coloured by ``surface`` (default k_y) on a
                        blue-white-red scale (see ``/world/legend``)
``/world/reference``    static ``LineStrips3D``: the undeformed reference
                        line and the undeformed leading and trailing edges
``/world/beam``         ``LineStrips3D``: the deformed reference line, one
                        strip per member, root to tip
``/world/frames``       ``Arrows3D``: w_x (red), w_y (green), w_z (blue),
                        short (0.4 of the chord), at the stations only
                        (``frames="all"``: every node, ``"none"``: none)
``/world/stations``     ``Points3D`` labelled with the station names
``/world/loads``        ``Arrows3D``: active forces (distributed loads as
                        q*ds at element mid nodes), labelled with their
                        magnitude in N, drawn at ONE scale for the whole
                        recording, ``load_scale`` m per N (default
                        :func:`~strainbeam_ros.viz.geometry.default_load_scale`:
                        model length / model weight rounded down to 1-2-5,
                        0.1 m/N on the default wing); the text panel states it
``/world/legend``       the colour bar of the surface (``Mesh3D``) under the
                        span, and its labels (``/world/legend/labels``).
                        The colour limit is ``surface_limit`` if given, else
                        it grows in steps (1, 1.5, 2, 3, 5, 7 x 10^k) with the largest magnitude
                        seen so far and never shrinks
``/description``        static ``TextDocument`` (markdown): model, loads,
                        what the views show
``/strain/<c>``         ``Scalars``: c in eps_x [microstrain], k_x, k_y, k_z
                        [1/m], one series per element named by its member
                        and the arc length s [m] of its mid point
                        (``s=0.5 m [1/m]``), coloured root (purple) to tip
                        (yellow); five chosen stations shown, the others
                        one click away in the legend
``/gauges``             ``Scalars`` [microstrain], one series per gauge
                        (``root_upper [µε]``)

The default blueprint: the 3D view (eye ahead of the leading edge looking
along the chord at the span, 1-2-5 m grid) over the text panel, beside
the gauges and the strain tabs (k_y first); every time axis is linked to
the global time cursor.

Modes: ``save`` (write an .rrd file), ``spawn`` (start a local viewer),
``connect`` (gRPC to a running viewer, ``url`` e.g.
``rerun+http://127.0.0.1:9876/proxy``), ``serve`` (a gRPC server in this
process; binds to 127.0.0.1 unless ``url`` names another address,
``host:port`` or ``rerun+http://host:port/proxy``; view it with
``rerun rerun+http://127.0.0.1:9876/proxy``).
"""

from __future__ import annotations

import datetime as _dt
import os
import re
import uuid
from dataclasses import replace

import numpy as np

from .batch_worker import BatchWorker
from .frame import MirrorFrame
from .geometry import (WingSurface, camera, default_load_scale, diverging_colors,
                       element_positions, gradient_colors, lift_scale, load_arrows,
                       model_extent, model_name, nice_ceil, undeformed_H)
from .world_view import WorldView

MODES = ("off", "spawn", "connect", "save", "serve")
STRAIN_COMPONENTS = ("eps_x", "k_x", "k_y", "k_z")
DEFAULT_SERVE_HOST = "127.0.0.1"
DEFAULT_PORT = 9876
#: frames drawn: at the stations (default), at every node, none
FRAME_CHOICES = ("stations", "all", "none")
#: unit of each strain component in the viewer and the factor from SI to it
#: (one unit for extension and gauges everywhere: microstrain)
UNITS = {"eps_x": ("µε", 1e6), "k_x": ("1/m", 1.0), "k_y": ("1/m", 1.0),
         "k_z": ("1/m", 1.0)}
GAUGE_UNIT = ("µε", 1e6)
TITLES = {"k_y": "k_y flap bending curvature", "k_z": "k_z edge bending curvature",
          "k_x": "k_x twist rate", "eps_x": "eps_x extension"}
#: steps of the growing colour limit of the surface (times a power of ten):
#: finer than 1-2-5 so the colours use most of the scale
LIMIT_STEPS = (1.0, 1.5, 2.0, 3.0, 5.0, 7.0)
#: spanwise fractions of the series shown by default (the rest are hidden)
SHOWN_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
_GAUGE_COLORS = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40],
                          [148, 103, 189], [140, 86, 75], [227, 119, 194], [127, 127, 127],
                          [188, 189, 34], [23, 190, 207]], np.uint8)


class RerunUnavailable(RuntimeError):
    """rerun-sdk is not installed or cannot open the requested sink."""


def _import_rerun():
    try:
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError as exc:  # pragma: no cover - depends on the machine
        raise RerunUnavailable(
            "rerun_mode needs the Python package rerun-sdk "
            "(pip install 'rerun-sdk==0.41.*'): " + str(exc)) from exc
    return rr, rrb


def parse_serve_address(url: str):
    """``''`` -> (127.0.0.1, 9876); ``host:port``, ``host``, ``:port`` or
    ``rerun+http://host:port/proxy`` -> (host, port)."""
    url = (url or "").strip()
    if not url:
        return DEFAULT_SERVE_HOST, DEFAULT_PORT
    m = re.match(r"^(?:[a-z+]+://)?(\[[^\]]*\]|[^:/]*)(?::(\d+))?(?:/.*)?$", url)
    if not m:
        raise ValueError(f"cannot read a host and port from rerun_url '{url}'")
    host = m.group(1).strip("[]") or DEFAULT_SERVE_HOST
    port = int(m.group(2)) if m.group(2) else DEFAULT_PORT
    if not 0 < port < 65536:
        raise ValueError(f"port {port} out of range in rerun_url '{url}'")
    return host, port


def default_rrd_path() -> str:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return os.path.abspath(f"strainbeam_{stamp}.rrd")


class RerunMirror:
    """Logs the beam state to one rerun recording.

    ``model``: an indexed :class:`strainbeam_ros.beam.model.Model`;
    ``gauge_names``: labels of the gauge vector passed to :meth:`log`
    (readings in strain, shown in microstrain);
    ``frames``: node frames drawn, one of :data:`FRAME_CHOICES`;
    ``load_scale``: arrow length per force [m/N], fixed for the recording
    (None: :func:`~strainbeam_ros.viz.geometry.default_load_scale`);
    ``surface``: strain component colouring the surface (k_y default);
    ``surface_limit``: fixed colour limit in that component's viewer unit
    (None: grows with the data in steps of LIMIT_STEPS);
    ``notes``: markdown appended to the text panel (e.g. the loads played);
    ``root_members`` / ``imu_names``: flight outputs plotted when given
    (the flight fields of a :class:`~strainbeam_ros.viz.frame.MirrorFrame`):
    root wrench per root member under ``/flight/root_wrench/<member>``
    (fx fy fz [N], mx my mz [N m], body frame) and IMU readings under
    ``/flight/imu/<name>`` (specific force [m/s^2], angular velocity
    [rad/s], the IMU's frame), one ``Scalars`` vector per entity and tick.
    """

    def __init__(self, model, mode="save", url="", path="", app_id="strainbeam_ros",
                 recording_id=None, gauge_names=(), logger=None, frames="stations",
                 load_scale=None, surface="k_y", surface_limit=None, notes="",
                 root_members=(), imu_names=(), world_view=False, ground_altitude=0.0,
                 start_position=None):
        if mode not in MODES or mode == "off":
            raise ValueError(f"rerun mode must be one of {', '.join(MODES[1:])}, got '{mode}'")
        if frames not in FRAME_CHOICES:
            raise ValueError(f"frames must be one of {', '.join(FRAME_CHOICES)}, got '{frames}'")
        if surface not in STRAIN_COMPONENTS:
            raise ValueError(f"surface must be one of {', '.join(STRAIN_COMPONENTS)}, "
                             f"got '{surface}'")
        rr, rrb = _import_rerun()
        self.rr = rr
        #: free flight (viz/world_view.py): the aircraft's entities under
        #: /world/aircraft (moved by a Transform3D each tick), its trail and
        #: a ground grid in the world frame (odom, ENU); else under /world
        self.world = WorldView(model_extent(model), ground_altitude, start_position) \
            if world_view else None
        self.B = "/world/aircraft" if world_view else "/world"
        self.model = model
        self.mode = mode
        self.name = model_name(model)
        self.extent = model_extent(model)
        self.gauge_names = list(gauge_names)
        self.root_members = list(root_members)
        self.imu_names = list(imu_names)
        self.frames = frames
        self.load_scale = float(load_scale) if load_scale is not None else \
            default_load_scale(model)
        if not self.load_scale > 0.0:
            raise ValueError(f"load_scale must be > 0 m/N, got {load_scale}")
        self.surface = surface
        self._surface_j = STRAIN_COMPONENTS.index(surface)
        self._fixed_limit = surface_limit is not None
        self.surface_limit = float(surface_limit) if surface_limit is not None else 0.0
        self.notes = notes
        self._had_loads = False
        self._lift_scale = None
        # the worker (start_worker): none yet, frames are logged at once
        self._worker = None
        self.dropped = 0
        self.errors = []
        self._H0 = undeformed_H(model)
        self._wing = WingSurface(model)
        chords = model.chords()
        self.frame_len = float(min(0.4 * np.median(chords), 0.05 * self.extent))
        self.eye, self.look_target, self.up = camera(model, self._H0)
        self.grid_spacing = nice_ceil(self.extent / 16.0)
        rid = recording_id or f"{self.name}-{_dt.datetime.now():%Y%m%d-%H%M%S}-" \
                              f"{uuid.uuid4().hex[:8]}"
        self.rec = rr.RecordingStream(app_id, recording_id=rid)
        bp = self.blueprint(rrb)
        self.target = ""
        if mode == "save":
            self.path = os.path.abspath(path) if path else default_rrd_path()
            d = os.path.dirname(self.path)
            if d and not os.path.isdir(d):
                raise RerunUnavailable(f"rerun_path folder does not exist: {d}")
            self.rec.save(self.path, default_blueprint=bp)
            self.target = self.path
        elif mode == "spawn":
            self.rec.spawn(default_blueprint=bp)
            self.target = "spawned viewer"
        elif mode == "connect":
            self.rec.connect_grpc(url or None, default_blueprint=bp)
            self.target = url or "rerun+http://127.0.0.1:9876/proxy"
        elif mode == "serve":
            host, port = parse_serve_address(url)
            self.rec.set_sinks(rr.GrpcServerSink(bind_ip=host, port=port), default_blueprint=bp)
            shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
            self.target = f"rerun+http://{shown}:{port}/proxy (bound to {host})"
        self.rec.send_recording_name(self.name)
        self._log_static()

    # ---------------------------------------------------------------- setup
    def _unit(self, c):
        return UNITS[c][0]

    def blueprint(self, rrb, time_panel=None):
        """3D view over the text panel | gauges over the strain tabs (k_y
        first); time axes linked to the global cursor.  ``time_panel``: an
        optional ``rrb.TimePanel`` (e.g. a time selection to loop over, for
        a screenshot)."""
        link = rrb.TimeAxis(link=rrb.components.LinkAxis.LinkToGlobal)
        strain_views = [rrb.TimeSeriesView(origin=f"/strain/{c}",
                                           name=f"{TITLES[c]} [{self._unit(c)}]",
                                           axis_x=link, plot_legend=rrb.PlotLegend(
                                               corner=rrb.components.Corner2D.LeftBottom))
                        for c in ("k_y", "k_z", "k_x", "eps_x")]
        right = []
        if self.gauge_names:
            right.append(rrb.TimeSeriesView(
                origin="/gauges", name=f"gauges: surface strain [{GAUGE_UNIT[0]}]",
                axis_x=link, plot_legend=rrb.PlotLegend(
                    corner=rrb.components.Corner2D.LeftBottom)))
        right.append(rrb.Tabs(*strain_views, active_tab=0))
        flight = ([rrb.TimeSeriesView(origin=f"/flight/root_wrench/{m}",
                                      name=f"root wrench {m} [N, N m]", axis_x=link)
                   for m in self.root_members]
                  + [rrb.TimeSeriesView(origin=f"/flight/imu/{u}",
                                        name=f"IMU {u} [m/s^2, rad/s]", axis_x=link)
                     for u in self.imu_names])
        if flight:
            right.append(rrb.Tabs(*flight, active_tab=0))
        view3d = rrb.Spatial3DView(
            origin="/world",
            name=f"{self.name}: wing coloured by {self.surface}, "
                 f"grid {self.grid_spacing:g} m",
            eye_controls=rrb.EyeControls3D(
                kind=rrb.Eye3DKind.Orbital, position=self.eye.tolist(),
                look_target=self.look_target.tolist(), eye_up=self.up.tolist()),
            line_grid=rrb.LineGrid3D(visible=True, spacing=self.grid_spacing))
        if self.world is not None:      # the camera follows the aircraft
            o = self.world.start
            view3d = rrb.Spatial3DView(
                origin="/world", name=f"{self.name} in free flight (odom frame, ENU), ground "
                                      f"grid {self.world.spacing:g} m",
                eye_controls=rrb.EyeControls3D(
                    kind=rrb.Eye3DKind.Orbital, position=(o + self.eye).tolist(),
                    look_target=(o + self.look_target).tolist(), eye_up=self.up.tolist(),
                    tracking_entity="/world/aircraft"),
                line_grid=rrb.LineGrid3D(visible=False))
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(view3d, rrb.TextDocumentView(origin="/description",
                                                          name="about this recording"),
                             row_shares=[5, 1]),
                rrb.Vertical(*right),
                column_shares=[3, 2],
            ),
            *([time_panel] if time_panel is not None else []),
            collapse_panels=True,
        )

    def description(self) -> str:
        """The text panel (markdown)."""
        m = self.model
        mems = ", ".join(f"{mem.name} ({mem.length:g} m, {mem.n_elements} elements)"
                         for mem in m.members)
        ch = m.chords()
        chord = f"{ch.min():g} m" if np.ptp(ch) == 0 else f"{ch.min():g}-{ch.max():g} m"
        g = np.linalg.norm(m.gravity)
        c, u = self.surface, self._unit(self.surface)
        lim = (f"fixed at +-{self.surface_limit:g} {u}" if self._fixed_limit else
               "grows with the data, never shrinks")
        text = (
            f"**{self.name}** (`{os.path.basename(str(m.source))}`): {mems}; chord {chord}; "
            f"gravity {'%g m/s^2' % g if g else 'off'}.  "
            f"**3D** (body frame, m, z up): surface coloured by {c} [{u}] (bar under the "
            f"span; limit {lim}); grey: undeformed reference line and edges; node frames "
            f"(red w_x, green w_y to the leading edge, blue w_z) "
            f"{'at the stations' if self.frames == 'stations' else self.frames}.  "
            f"**Loads**: orange point forces, pink distributed (q*ds per element), "
            f"{self.load_scale:g} m per N for the whole recording, labelled in N.  "
            f"**Plots**: gauges and extension in microstrain (µε), curvatures in 1/m; one "
            f"series per element by arc length s from the member root, purple (root) to "
            f"yellow (tip); click a legend entry to show or hide it.")
        if self.world is not None:
            text += ("\n\n**Free flight**: the world frame odom (ENU, m); the aircraft "
                     "moves with /world/aircraft, orange: its trail, green: the ground grid "
                     f"every {self.world.spacing:g} m at {self.world.ground:g} m; the camera "
                     "follows the aircraft.")
        if self.notes:
            text += "\n\n" + self.notes
        return text

    def _series(self, c):
        """SeriesLines of component c: names with units, root-to-tip gradient,
        a few stations visible."""
        pos = element_positions(self.model)
        single = len(self.model.members) == 1
        u = self._unit(c)
        names = [(f"s={s:.3g} m [{u}]" if single else f"{mem} s={s:.3g} m [{u}]")
                 for mem, s, _ in pos]
        colors = gradient_colors(np.array([f for _, _, f in pos]))
        visible = np.zeros(len(pos), bool)
        for i, mem in enumerate(self.model.members):
            e = np.asarray(self.model.member_elements(mem.name))
            if len(e) <= len(SHOWN_FRACTIONS) + 1:
                visible[e] = True
                continue
            for f in SHOWN_FRACTIONS:
                visible[e[min(len(e) - 1, int(round(f * (len(e) - 1))))]] = True
        return self.rr.SeriesLines(names=names, colors=colors, visible_series=visible)

    def _log_static(self):
        rr, m, rec = self.rr, self.model, self.rec
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("/description", rr.TextDocument(self.description(),
                                                media_type=rr.MediaType.MARKDOWN), static=True)
        for c in STRAIN_COMPONENTS:
            rec.log(f"/strain/{c}", self._series(c), static=True)
        if self.gauge_names:
            rec.log("/gauges", rr.SeriesLines(
                names=[f"{n} [{GAUGE_UNIT[0]}]" for n in self.gauge_names],
                colors=_GAUGE_COLORS[np.arange(len(self.gauge_names)) % len(_GAUGE_COLORS)]),
                static=True)
        for mem in self.root_members:
            rec.log(f"/flight/root_wrench/{mem}", rr.SeriesLines(
                names=["fx [N]", "fy [N]", "fz [N]", "mx [N m]", "my [N m]", "mz [N m]"]),
                static=True)
        for u in self.imu_names:
            rec.log(f"/flight/imu/{u}", rr.SeriesLines(
                names=["fx [m/s^2]", "fy [m/s^2]", "fz [m/s^2]", "wx [rad/s]", "wy [rad/s]",
                       "wz [rad/s]"]), static=True)
        # member strips: node lists (child members start at their own root
        # node, which coincides with the attachment node)
        self._strips = [np.asarray(m.member_nodes(mem.name)) for mem in m.members]
        self._station_nodes = np.array([st.node for st in m.stations.values()], int)
        self._station_labels = list(m.stations.keys())
        if self.frames == "all":
            self._frame_nodes = np.arange(m.n_nodes)
        elif self.frames == "stations":
            self._frame_nodes = (self._station_nodes if self._station_nodes.size else
                                 np.array([s[-1] for s in self._strips], int))
        else:
            self._frame_nodes = np.zeros(0, int)
        nf = self._frame_nodes.size
        frame_colors = np.tile(np.array([[230, 40, 40], [40, 200, 40], [60, 90, 255]],
                                         np.uint8), (nf, 1))
        # undeformed reference line and edges (static, grey)
        v0 = self._wing.vertices(self._H0)
        ref = [self._H0[s, 0] for s in self._strips]
        ref += [v0[2 * s] for s in self._strips] + [v0[2 * s + 1] for s in self._strips]
        rec.log(f"{self.B}/reference", rr.LineStrips3D(
            ref, colors=[[150, 150, 150]], radii=[0.0015 * self.extent]), static=True)
        # colours, labels, radii and the mesh topology are static; per tick
        # only positions, normals, colours and vectors are sent
        rec.log(f"{self.B}/surface", rr.Mesh3D.from_fields(
            triangle_indices=self._wing.triangles,
            face_rendering=rr.components.MeshFaceRendering.DoubleSided), static=True)
        rec.log(f"{self.B}/beam", rr.LineStrips3D.from_fields(
            colors=[[40, 40, 50]], radii=[0.002 * self.extent]), static=True)
        if nf:
            rec.log(f"{self.B}/frames", rr.Arrows3D.from_fields(
                colors=frame_colors, radii=[0.1 * self.frame_len]), static=True)
        if self._station_nodes.size:
            rec.log(f"{self.B}/stations", rr.Points3D.from_fields(
                labels=self._station_labels, radii=[0.006 * self.extent],
                colors=[[20, 20, 20]]), static=True)
        rec.log(f"{self.B}/loads", rr.Arrows3D.from_fields(radii=[0.003 * self.extent],
                                                        show_labels=True), static=True)
        self._log_legend_bar()
        if self.world is not None:
            self.world.log_static(rr, rec)

    def _log_legend_bar(self):
        """Static horizontal colour bar under the middle of the span (below
        the tip's usual reach, 0.32 of the model length down), in the plane
        of the span and up so it faces the default eye; -limit at the tip
        end (screen left from the default eye), +limit at the root end."""
        rr = self.rr
        pos0 = self._H0[:, 0]
        root = pos0[self.model.member_root_node[0]]
        span = pos0.mean(axis=0) - root
        span -= (span @ self.up) * self.up
        half = float(np.linalg.norm(span))
        span = span / half if half > 1e-9 else np.cross(self.up, np.array([1.0, 0.0, 0.0]))
        L = self.extent
        centre = root + max(half, 0.25 * L) * span - 0.32 * L * self.up
        hw = 0.2 * L                               # half width along the span
        h = 0.025 * L                              # height along up
        n = 21
        u = np.linspace(-1.0, 1.0, n)
        bottom = centre[None] - (u * hw)[:, None] * span[None]
        top = bottom + h * self.up[None]
        verts = np.stack([bottom, top], axis=1).reshape(-1, 3)
        k = np.arange(n - 1)
        tris = np.concatenate([np.stack([2 * k, 2 * k + 1, 2 * k + 2], 1),
                               np.stack([2 * k + 1, 2 * k + 3, 2 * k + 2], 1)])
        cols = np.repeat(diverging_colors(u, 1.0), 2, axis=0)
        self.rec.log(f"{self.B}/legend", rr.Mesh3D(
            vertex_positions=verts, triangle_indices=tris, vertex_colors=cols,
            face_rendering=rr.components.MeshFaceRendering.DoubleSided), static=True)
        below = -0.02 * L * self.up
        self._legend_pos = np.array([bottom[-1] + below, bottom[n // 2] + below,
                                     bottom[0] + below, top[n // 2] + 0.03 * L * self.up])
        if self._fixed_limit:
            self._log_legend_labels(static=True)

    def _log_legend_labels(self, static=False):
        u = self._unit(self.surface)
        lim = self.surface_limit
        labels = [f"+{lim:g} {u}", "0", f"-{lim:g} {u}",
                  f"surface colour: {TITLES[self.surface]} [{u}]"]
        self.rec.log(f"{self.B}/legend/labels", self.rr.Points3D(
            self._legend_pos, labels=labels, radii=[0.001 * self.extent],
            colors=[[20, 20, 20]], show_labels=True), static=static)

    # ---------------------------------------------------------------- per tick
    def log(self, frame: MirrorFrame):
        """Log one tick (a :class:`~strainbeam_ros.viz.frame.MirrorFrame`).
        The lift arrows ``/world/lift`` keep the scale of the first
        (:func:`~strainbeam_ros.viz.geometry.lift_scale`); the vertical force
        per unit span is plotted as ``/flight/lift`` [N/m] by strip."""
        # one tick: plain log calls (a one-row send_columns costs more)
        rr, rec = self.rr, self.rec
        t = frame.t
        rec.set_time("sim_time", duration=float(t))
        H = np.asarray(frame.H, float)
        pos = H[:, 0]
        rec.log(f"{self.B}/beam",
                rr.LineStrips3D.from_fields(strips=[pos[s] for s in self._strips]))
        if self._frame_nodes.size:
            fn = self._frame_nodes
            rec.log(f"{self.B}/frames", rr.Arrows3D.from_fields(
                origins=np.repeat(pos[fn], 3, axis=0),
                vectors=(H[fn, 1:4] * self.frame_len).reshape(-1, 3)))
        if self._station_nodes.size:
            rec.log(f"{self.B}/stations", rr.Points3D.from_fields(
                positions=pos[self._station_nodes]))
        eps = np.asarray(frame.eps, float)
        sf = self._surface_values(eps[None], float(t))[0]
        rec.log(f"{self.B}/surface", rr.Mesh3D.from_fields(
            vertex_positions=self._wing.vertices(H), vertex_normals=self._wing.normals(H),
            vertex_colors=diverging_colors(self._wing.node_values(sf), self.surface_limit)))
        for j, c in enumerate(STRAIN_COMPONENTS):
            f = UNITS[c][1]
            rec.log(f"/strain/{c}", rr.Scalars(eps[:, j] * f if f != 1.0 else eps[:, j]))
        if frame.gauges is not None and self.gauge_names:
            rec.log("/gauges", rr.Scalars(np.asarray(frame.gauges, float) * GAUGE_UNIT[1]))
        if frame.has_loads or self._had_loads:
            self._log_loads(H, frame.point_loads, frame.distributed_loads)
        if frame.has_flight:
            for path, row in self._flight_rows(frame):
                rec.log(path, rr.Scalars(row))
        if frame.lift is not None:
            self._log_lift(frame.lift)
        if self.world is not None and frame.body_position is not None:
            self.world.log(rr, rec, frame)

    def _log_lift(self, lift):
        rr, rec = self.rr, self.rec
        o, f = (np.asarray(v, float) for v in lift)
        if self._lift_scale is None:
            self._lift_scale = lift_scale(f, self.extent)
            if self._lift_scale is None:
                return
        rec.log(f"{self.B}/lift", rr.Arrows3D(origins=o, vectors=f * self._lift_scale,
                                           colors=[[50, 180, 255]]))
        rec.log("/flight/lift", rr.Scalars(f[:, 2]))

    def _flight_rows(self, frame: MirrorFrame):
        """[(entity, (6,) values)] of one frame's flight outputs."""
        F, M, fi, wi = (np.zeros((0, 3)) if v is None else np.asarray(v, float).reshape(-1, 3)
                        for v in (frame.root_force, frame.root_moment,
                                  frame.imu_specific_force, frame.imu_angular_velocity))
        rows = [(f"/flight/root_wrench/{m}", np.r_[F[i], M[i]])
                for i, m in enumerate(self.root_members) if i < len(F)]
        rows += [(f"/flight/imu/{u}", np.r_[fi[i], wi[i]])
                 for i, u in enumerate(self.imu_names) if i < len(fi)]
        return rows

    def _surface_values(self, eps, t0):
        """(K, n_e) surface quantity in its viewer unit; grows the colour
        limit (and relogs the legend at ``t0``) when the values exceed it."""
        sf = UNITS[self.surface][1] * eps[:, :, self._surface_j]
        if not self._fixed_limit:
            peak = float(np.max(np.abs(sf))) if sf.size else 0.0
            if peak > self.surface_limit and np.isfinite(peak):
                self.surface_limit = nice_ceil(peak, LIMIT_STEPS)
                self.rec.set_time("sim_time", duration=t0)
                self._log_legend_labels()
        return sf

    def log_batch(self, frames):
        """Log several ticks at once as columns (``send_columns``), one call
        per entity for the whole batch.  ``frames``: MirrorFrames in time
        order."""
        rr, rec = self.rr, self.rec
        K = len(frames)
        if K == 0:
            return
        if K == 1:
            self.log(frames[0])
            return
        ts = np.array([float(fr.t) for fr in frames])
        # whole nanoseconds, rounded (float seconds would be truncated: 0.1 s
        # would become 99999999 ns)
        idx = [rr.TimeColumn("sim_time", duration=np.round(ts * 1e9).astype("timedelta64[ns]"))]
        Hs = np.stack([np.asarray(fr.H, float) for fr in frames])           # (K, N, 4, 3)
        pos = Hs[:, :, 0]                                                  # (K, N, 3)
        rec.send_columns(f"{self.B}/beam", indexes=idx, columns=rr.LineStrips3D.columns(
            strips=[pos[k][s] for k in range(K) for s in self._strips]).partition(
            [len(self._strips)] * K))
        nf = self._frame_nodes.size
        if nf:
            axes = Hs[:, self._frame_nodes, 1:4]                            # (K, nf, 3, 3)
            rec.send_columns(f"{self.B}/frames", indexes=idx, columns=rr.Arrows3D.columns(
                origins=np.repeat(pos[:, self._frame_nodes], 3, axis=1).reshape(-1, 3),
                vectors=(axes * self.frame_len).reshape(-1, 3)).partition([3 * nf] * K))
        if self._station_nodes.size:
            ns = self._station_nodes.size
            rec.send_columns(f"{self.B}/stations", indexes=idx, columns=rr.Points3D.columns(
                positions=pos[:, self._station_nodes].reshape(-1, 3)).partition([ns] * K))
        eps = np.stack([np.asarray(fr.eps, float) for fr in frames])         # (K, n_e, 4)
        ne = eps.shape[1]
        # surface: colour limit first (it may grow with this batch), then
        # vertices, normals and colours of every tick
        sf = self._surface_values(eps, float(ts[0]))
        nv = self._wing.n_vertices
        colors = diverging_colors(self._wing.node_values(sf), self.surface_limit)
        rec.send_columns(f"{self.B}/surface", indexes=idx, columns=rr.Mesh3D.columns(
            vertex_positions=self._wing.vertices(Hs).reshape(-1, 3),
            vertex_normals=self._wing.normals(Hs).reshape(-1, 3),
            vertex_colors=colors.reshape(-1, 3)).partition([nv] * K))
        for j, c in enumerate(STRAIN_COMPONENTS):
            f = UNITS[c][1]
            vals = eps[:, :, j] * f if f != 1.0 else eps[:, :, j]
            rec.send_columns(f"/strain/{c}", indexes=idx, columns=rr.Scalars.columns(
                scalars=vals.ravel()).partition([ne] * K))
        if self.gauge_names and all(fr.gauges is not None for fr in frames):
            g = np.stack([np.asarray(fr.gauges, float) for fr in frames]) * GAUGE_UNIT[1]
            rec.send_columns("/gauges", indexes=idx, columns=rr.Scalars.columns(
                scalars=g.ravel()).partition([g.shape[1]] * K))
        # load arrows: one column call for the ticks with loads (their
        # number may change from tick to tick), a Clear when they go
        self._send_loads(frames, ts)
        for k, fr in enumerate(frames):
            # lift: at the marker rate only (a few per batch), plain log calls
            if fr.lift is not None:
                rec.set_time("sim_time", duration=float(ts[k]))
                self._log_lift(fr.lift)
        if self.world is not None:
            self.world.send(rr, rec, frames)
        fl = [(k, fr) for k, fr in enumerate(frames) if fr.has_flight]
        if fl:
            fidx = [rr.TimeColumn("sim_time", duration=np.round(
                ts[[k for k, _ in fl]] * 1e9).astype("timedelta64[ns]"))]
            per = [self._flight_rows(f) for _, f in fl]
            for j, (path, _) in enumerate(per[0]):
                vals = np.stack([p[j][1] for p in per])                  # (K', 6)
                rec.send_columns(path, indexes=fidx, columns=rr.Scalars.columns(
                    scalars=vals.ravel()).partition([6] * len(per)))

    def _send_loads(self, frames, ts):
        rr, rec = self.rr, self.rec
        rows, times = [], []
        for fr, t in zip(frames, ts):
            if not (fr.has_loads or self._had_loads):
                continue
            o, v, kinds = load_arrows(self.model, np.asarray(fr.H, float), fr.point_loads,
                                      fr.distributed_loads)
            if len(v):
                rows.append((o, v, kinds))
                times.append(t)
                self._had_loads = True
            else:
                rec.set_time("sim_time", duration=float(t))
                rec.log(f"{self.B}/loads", rr.Clear(recursive=False))
                self._had_loads = False
        if not rows:
            return
        o = np.concatenate([r[0] for r in rows])
        v = np.concatenate([r[1] for r in rows])
        kinds = [k for r in rows for k in r[2]]
        mag = np.linalg.norm(v, axis=1)
        colors = np.array([[255, 150, 0] if kd == "point" else [255, 100, 200] for kd in kinds],
                          np.uint8)
        t = np.round(np.asarray(times) * 1e9).astype("timedelta64[ns]")
        rec.send_columns(f"{self.B}/loads", indexes=[rr.TimeColumn("sim_time", duration=t)],
                         columns=rr.Arrows3D.columns(
                             origins=o, vectors=v * self.load_scale, colors=colors,
                             labels=[f"{f:.3g} N" for f in mag]).partition(
                             [len(r[1]) for r in rows]))

    def _log_loads(self, H, point_loads, distributed_loads):
        rr, rec = self.rr, self.rec
        o, v, kinds = load_arrows(self.model, H, point_loads, distributed_loads)
        if len(v):
            mag = np.linalg.norm(v, axis=1)
            colors = [[255, 150, 0] if kd == "point" else [255, 100, 200] for kd in kinds]
            labels = [f"{f:.3g} N" for f in mag]
            rec.log(f"{self.B}/loads", rr.Arrows3D.from_fields(
                origins=o, vectors=v * self.load_scale, colors=colors, labels=labels))
            self._had_loads = True
        elif self._had_loads:
            rec.log(f"{self.B}/loads", rr.Clear(recursive=False))
            self._had_loads = False

    # ---------------------------------------------------------------- threaded
    def start_worker(self, max_queue=200, batch=20):
        """Log from a worker thread (:class:`~strainbeam_ros.viz.batch_worker.BatchWorker`):
        :meth:`submit` only enqueues; the worker sends whatever has queued
        up (up to ``batch`` ticks) as columns in one go, so the caller's
        tick is not slowed by the logging.  Frames beyond ``max_queue``
        waiting ones are dropped and counted in ``dropped``; the first
        logging error is in ``errors``."""
        self.dropped = 0
        self.errors = []
        self._worker = BatchWorker(self.log_batch, max_queue=max_queue, batch=batch,
                                   name="rerun_mirror", errors=self.errors)

    def submit(self, frame: MirrorFrame):
        """Queue one tick for the worker (or log it now without one).  The
        frame's arrays must not be modified afterwards (its load lists are
        copied)."""
        if self._worker is None:
            self.log(frame)
            return
        if not self._worker.offer(replace(frame, point_loads=list(frame.point_loads),
                                          distributed_loads=list(frame.distributed_loads))):
            self.dropped += 1

    def close(self):
        """Drain the worker, flush everything (the .rrd file is complete
        afterwards)."""
        if self._worker is not None:
            self._worker.close(timeout=30.0)
            self._worker = None
        try:
            self.rec.flush(timeout_sec=10.0)
        except TypeError:  # pragma: no cover - older signature
            self.rec.flush()
        try:
            self.rec.disconnect()
        except Exception:  # pragma: no cover
            pass
