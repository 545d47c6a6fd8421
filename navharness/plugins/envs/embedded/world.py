"""MiniWorld rendering and motion for houses.

One `HouseWorld` (one MiniWorld env: one hidden GL context and frame buffer) serves every house
and every open episode of an Environment: each house is compiled once, one display list per room,
and switched in when an episode of it renders. (Stock MiniWorld compiles every env into display
list 1, so two stock envs in one process draw each other's scene.) A frame draws only the rooms
the camera can see through doorways, each clipped to its doorway's screen columns, which keeps a
whole house about as fast to render as MiniWorld's one-room envs.

Motion goes through MiniWorld's own `move_agent` / `turn_agent` with step sizes sampled from
`params.no_random()` (forward_step, turn_step exactly as configured, no drift). Collision is
`House.blocked`, the same test MiniWorld's `intersect` makes, so pure-geometry rollouts (ground
truth, oracle) and rendered episodes move identically.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import math
import threading

import numpy as np
import pyglet

pyglet.options["headless"] = True  # must precede the first pyglet.gl / miniworld import

from miniworld.entity import Box, MeshEnt  # noqa: E402
from miniworld.miniworld import MiniWorldEnv, Room  # noqa: E402
from miniworld.opengl import Texture  # noqa: E402
from miniworld.params import DEFAULT_PARAMS  # noqa: E402
from pyglet.gl import (  # noqa: E402
    GL_AMBIENT, GL_AMBIENT_AND_DIFFUSE, GL_COLOR_MATERIAL, GL_COMPILE, GL_DIFFUSE, GL_FRONT_AND_BACK,
    GL_GENERATE_MIPMAP_HINT, GL_LIGHT0, GL_LIGHTING, GL_LINEAR, GL_LINEAR_MIPMAP_LINEAR, GL_NICEST,
    GL_POLYGON, GL_POSITION, GL_QUADS, GL_RGB, GL_RGBA, GL_SCISSOR_TEST, GL_SMOOTH, GL_TEXTURE_2D,
    GL_TEXTURE_MAG_FILTER, GL_TEXTURE_MIN_FILTER, GL_UNSIGNED_BYTE, GLfloat, GLubyte, GLuint,
    glBegin, glBindTexture, glCallList, glColor3f, glColorMaterial, glDeleteLists, glDisable, glEnable,
    glEnd, glEndList, glGenerateMipmap, glGenLists, glGenTextures, glHint, glLightfv, glNewList,
    glNormal3f, glScissor, glShadeModel, glTexCoord2f, glTexImage2D, glTexParameteri, glVertex3f,
)

from navharness.plugins.envs.embedded.house import (  # noqa: E402
    CEILING_TEX, DOOR_HEIGHT, LANDMARKS, ROOM_STYLES, WALL_HEIGHT, House, RoomStyle,
)
from navharness.types import Action  # noqa: E402

# GL work of all HouseWorlds in the process is serialised: pyglet is not thread-safe and the
# contexts share textures and display lists.
GL_LOCK = threading.RLock()

CAMERA_HEIGHT = 1.25  # VLN-CE's R2R-CE sensor height (MiniWorld's 1.5 hides nearby landmarks)
LIGHT_AMBIENT = [0.55, 0.55, 0.55]  # bright and flat, so a wall's hue reads the same from any side
LIGHT_DIFFUSE = [0.55, 0.55, 0.55]
BACKGROUND = [0.5, 0.5, 0.5]


class _GLTexture:
    """What MiniWorld's Texture and ObjMesh need from a pyglet texture: target, id, size."""

    def __init__(self, tex_id: int, width: int, height: int):
        self.target, self.id, self.width, self.height = GL_TEXTURE_2D, tex_id, width, height


def _load_texture(cls, path: str) -> _GLTexture:
    """MiniWorld's Texture.load with the same upload (RGBA, mipmaps, trilinear), decoded by OpenCV:
    pyglet converts pixel formats in pure Python, which took ~0.4 s per 1024x1024 texture."""
    import cv2

    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGRA)
    elif img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2BGRA)
    rgba = np.ascontiguousarray(cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)[::-1])  # GL rows start at the bottom
    h, w = rgba.shape[:2]
    tex_id = GLuint(0)
    glGenTextures(1, ctypes.byref(tex_id))
    glBindTexture(GL_TEXTURE_2D, tex_id)
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba.ctypes.data_as(ctypes.POINTER(GLubyte)))
    glHint(GL_GENERATE_MIPMAP_HINT, GL_NICEST)
    glGenerateMipmap(GL_TEXTURE_2D)
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR)
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR)
    glBindTexture(GL_TEXTURE_2D, 0)
    return _GLTexture(tex_id.value, w, h)


@contextlib.contextmanager
def _fast_texture_loading():
    """Swap in `_load_texture` while a house loads its textures and meshes (under GL_LOCK)."""
    original = Texture.__dict__["load"]
    Texture.load = classmethod(_load_texture)
    try:
        yield
    finally:
        Texture.load = original


class TintedRoom(Room):
    """A MiniWorld room whose floor and walls are tinted (texture x colour), per room type."""

    def __init__(self, outline: np.ndarray, style: RoomStyle):
        super().__init__(outline, wall_height=WALL_HEIGHT, floor_tex=style.floor_tex, wall_tex=style.wall_tex, ceil_tex=CEILING_TEX)
        self.style = style

    def _render(self):
        glColor3f(*self.style.floor_tint)
        self.floor_tex.bind()
        glBegin(GL_POLYGON)
        glNormal3f(0, 1, 0)
        for v, t in zip(self.floor_verts, self.floor_texcs):
            glTexCoord2f(*t)
            glVertex3f(*v)
        glEnd()

        glColor3f(1, 1, 1)
        self.ceil_tex.bind()
        glBegin(GL_POLYGON)
        glNormal3f(0, -1, 0)
        for v, t in zip(self.ceil_verts, self.ceil_texcs):
            glTexCoord2f(*t)
            glVertex3f(*v)
        glEnd()

        glColor3f(*self.style.wall_tint)
        self.wall_tex.bind()
        glBegin(GL_QUADS)
        for v, n, t in zip(self.wall_verts, self.wall_norms, self.wall_texcs):
            glNormal3f(*n)
            glTexCoord2f(*t)
            glVertex3f(*v)
        glEnd()


class StaticBox(Box):
    """A coloured box that never moves, so it goes into the display list."""

    @property
    def is_static(self):
        return True


class _Scene:
    def __init__(self, rooms, entities, wall_segs, lists, light_pos, extents):
        self.rooms, self.entities, self.wall_segs = rooms, entities, wall_segs
        self.lists, self.light_pos, self.extents = lists, light_pos, extents  # lists: room index -> display list


class HouseWorld(MiniWorldEnv):
    def __init__(self, width: int = 640, height: int = 480, forward_meters: float = 0.25,
                 turn_degrees: float = 15.0, hfov: float = 90.0):
        params = DEFAULT_PARAMS.no_random()
        params.set("forward_step", float(forward_meters))
        params.set("forward_drift", 0.0)
        params.set("turn_step", float(turn_degrees))
        fov_y = 2 * math.degrees(math.atan(math.tan(math.radians(hfov) / 2) * height / width))
        params.set("cam_fov_y", fov_y)
        params.set("cam_height", CAMERA_HEIGHT)
        params.set("light_ambient", LIGHT_AMBIENT)
        params.set("light_color", LIGHT_DIFFUSE)
        params.set("sky_color", BACKGROUND)  # only visible through sub-pixel cracks at room edges
        self._scenes: dict[str, _Scene] = {}
        self._house: House | None = None
        self._lists: dict[int, int] = {}
        self._hfov = float(hfov)
        self.cull = True  # draw only the rooms the camera can see (off: everything, for tests)
        with GL_LOCK, _fast_texture_loading(), contextlib.redirect_stdout(io.StringIO()):  # MSAA fallback print
            super().__init__(obs_width=width, obs_height=height, window_width=16, window_height=16,
                             params=params, domain_rand=False)

    # -- MiniWorld hooks ------------------------------------------------------------------
    def _gen_world(self):
        # The base class's reset() wants a world; houses are switched in by activate().
        self.add_rect_room(0, 1, 0, 1)
        self.place_agent(pos=np.array([0.5, 0.0, 0.5]), dir=0.0)

    def _render_static(self):
        # Only the base class's placeholder world comes through here; houses are compiled in _build.
        self._lists = {0: self._compile(self.rooms, [e for e in self.entities if e.is_static])}

    @staticmethod
    def _compile(rooms, entities) -> int:
        list_id = glGenLists(1)
        glNewList(list_id, GL_COMPILE)
        glEnable(GL_TEXTURE_2D)  # a Box leaves texturing off
        for room in rooms:
            room._render()
        for ent in entities:
            ent.render()
        glEndList()
        return list_id

    def _render_world(self, frame_buffer, render_agent):
        glLightfv(GL_LIGHT0, GL_POSITION, (GLfloat * 4)(*self.light_pos, 1))
        glLightfv(GL_LIGHT0, GL_AMBIENT, (GLfloat * 4)(*self.light_ambient, 1))
        glLightfv(GL_LIGHT0, GL_DIFFUSE, (GLfloat * 4)(*self.light_color, 1))
        glEnable(GL_LIGHTING)
        glEnable(GL_LIGHT0)
        glShadeModel(GL_SMOOTH)
        glEnable(GL_COLOR_MATERIAL)
        glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE)
        if self._house is None or render_agent or not self.cull:  # render_agent: MiniWorld's top view
            for list_id in self._lists.values():
                glCallList(list_id)
        else:
            # Nearest room first (hidden surfaces fail the depth test early); a room seen through
            # a doorway is drawn only in the screen columns of that doorway.
            x, _, z = self.agent.pos
            w, h = frame_buffer.width, frame_buffer.height
            t = math.tan(math.radians(self._hfov) / 2)
            glEnable(GL_SCISSOR_TEST)
            for index, lo, hi in self._house.visible_rooms(float(x), float(z), float(self.agent.dir), self._hfov):
                left = max(0, int(math.floor((1 - math.tan(hi) / t) / 2 * w)) - 1)
                right = min(w, int(math.ceil((1 - math.tan(lo) / t) / 2 * w)) + 1)
                if right > left:
                    glScissor(left, 0, right - left, h)
                    glCallList(self._lists[index])
            glDisable(GL_SCISSOR_TEST)
        if render_agent:
            self.agent.render()
        return frame_buffer.resolve()

    def intersect(self, ent, pos, radius):
        if self._house is None:
            return False
        return self._house.blocked(float(pos[0]), float(pos[2]), radius)

    # -- houses ---------------------------------------------------------------------------
    def activate(self, house: House) -> None:
        """Make `house` the current scene (built and compiled on first use)."""
        if self._house is not None and self._house.house_id == house.house_id:
            return
        self.shadow_window.switch_to()
        scene = self._scenes.get(house.house_id)
        if scene is None:
            with _fast_texture_loading():
                scene = self._build(house)
        self.rooms, self.entities, self.wall_segs = scene.rooms, scene.entities, scene.wall_segs
        self._lists, self.light_pos = scene.lists, scene.light_pos
        self.min_x, self.max_x, self.min_z, self.max_z = scene.extents
        self._house = house

    def _build(self, house: House) -> _Scene:
        self.rooms, self.entities, self.wall_segs = [], [], []
        for r in house.rooms:
            outline = np.array([[r.x1, r.z1], [r.x1, r.z0], [r.x0, r.z0], [r.x0, r.z1]])  # add_rect_room's order
            room = TintedRoom(outline, ROOM_STYLES[r.type])
            # Edges of that outline: 0 east (x = x1), 1 north (z = z0), 2 west (x = x0), 3 south (z = z1).
            for axis, line, lo, hi in house.portals(r):
                if axis == "x":
                    room.add_portal(1 if abs(line - r.z0) < 1e-6 else 3, min_x=lo, max_x=hi, max_y=DOOR_HEIGHT)
                else:
                    room.add_portal(0 if abs(line - r.x1) < 1e-6 else 2, min_z=lo, max_z=hi, max_y=DOOR_HEIGHT)
            self.rooms.append(room)
        for lm in house.landmarks:
            style = LANDMARKS[lm.name]
            ent = MeshEnt(style.mesh, style.height, static=True) if style.mesh else StaticBox(style.box_colour, style.height)
            ent.randomize(self.params, None)  # defaults only: a Box gets its exact colour
            ent.pos, ent.dir, ent.radius = np.array([lm.x, 0.0, lm.z]), lm.dir, style.radius
            self.entities.append(ent)
        self._gen_static_data()
        x0, x1, z0, z1 = house.bounds
        self.light_pos = [(x0 + x1) / 2, WALL_HEIGHT - 0.2, (z0 + z1) / 2]
        # One display list per room (its landmarks included), so only visible rooms are drawn.
        self._lists = {r.index: self._compile([self.rooms[r.index]], [e for e, lm in zip(self.entities, house.landmarks) if lm.room == r.index])
                       for r in house.rooms}
        scene = _Scene(self.rooms, self.entities, self.wall_segs, self._lists, self.light_pos, (x0, x1, z0, z1))
        self._scenes[house.house_id] = scene
        return scene

    # -- the two things an episode needs ----------------------------------------------------
    def act(self, house: House, position: tuple[float, float], heading: float, action: Action) -> tuple[tuple[float, float], float, bool]:
        """One primitive from (x, z, heading) with MiniWorld's motion: returns the new pose and `blocked`."""
        with GL_LOCK:
            self.activate(house)
            self.agent.pos = np.array([position[0], 0.0, position[1]])
            self.agent.dir = heading
            blocked = False
            if action == Action.FORWARD:
                blocked = not self.move_agent(self.params.sample(None, "forward_step"), self.params.sample(None, "forward_drift"))
            elif action == Action.LEFT:
                self.turn_agent(self.params.sample(None, "turn_step"))
            elif action == Action.RIGHT:
                self.turn_agent(-self.params.sample(None, "turn_step"))
            return (float(self.agent.pos[0]), float(self.agent.pos[2])), float(self.agent.dir), blocked

    def observe(self, house: House, position: tuple[float, float], heading: float, depth: bool = False):
        """First-person RGB (H, W, 3 uint8) and optionally depth (H, W) in metres."""
        with GL_LOCK:
            self.activate(house)
            self.agent.pos = np.array([position[0], 0.0, position[1]])
            self.agent.dir = heading
            rgb = self.render_obs(self.obs_fb).copy()
            dmap = self.obs_fb.get_depth_map(0.04, 100.0)[:, :, 0].copy() if depth else None
            return rgb, dmap

    def forget(self, house_id: str) -> None:
        scene = self._scenes.pop(house_id, None)
        if scene is not None:
            with GL_LOCK:
                self.shadow_window.switch_to()
                for list_id in scene.lists.values():
                    glDeleteLists(list_id, 1)
            if self._house is not None and self._house.house_id == house_id:
                self._house = None

    def close(self):
        with GL_LOCK:
            for house_id in list(self._scenes):
                self.forget(house_id)
            super().close()
            self.shadow_window.close()
