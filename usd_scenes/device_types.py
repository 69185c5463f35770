"""The device-side scene layout every kernel receives: one `SceneData` struct."""

import warp as wp


@wp.struct
class MaterialData:
    kind: int
    diffuse: wp.vec3
    f0: wp.vec3
    alpha_x: float
    alpha_y: float


@wp.struct
class LightData:
    kind: int
    radiance: wp.vec3
    center: wp.vec3
    ax: wp.vec3  # rect: half extent along local X; others: unit local X
    ay: wp.vec3  # rect: half extent along local Y; others: unit local Y
    n: wp.vec3  # unit emission direction (local -Z) for rect and disk; unit local Z otherwise
    radius: float
    half_length: float
    area: float
    two_sided: int
    tri_start: int  # MESH: range into SceneData.emit_tris / emit_cdf
    tri_count: int


@wp.struct
class SceneData:
    mesh: wp.uint64
    points: wp.array(dtype=wp.vec3)
    indices: wp.array(dtype=wp.int32)
    tri_material: wp.array(dtype=wp.int32)
    tri_light: wp.array(dtype=wp.int32)
    corner_normals: wp.array(dtype=wp.vec3)
    corner_tangents: wp.array(dtype=wp.vec3)
    materials: wp.array(dtype=MaterialData)
    lights: wp.array(dtype=LightData)
    light_cdf: wp.array(dtype=float)  # num_lights + 1 entries, light selection by power
    num_lights: int
    emit_tris: wp.array(dtype=wp.int32)
    num_emit_tris: int  # 0: no mesh lights (emit_tris then holds one unused entry)
    emit_cdf: wp.array(dtype=float)  # per mesh light: cumulative area share, last entry 1
    dome: int  # index of the DomeLight, or -1
    dome_to_local: wp.mat33  # world direction -> dome-local direction
    dome_w: int
    dome_h: int
    dome_texels: wp.array(dtype=wp.vec3)
    dome_marginal: wp.array(dtype=float)  # dome_h + 1
    dome_conditional: wp.array(dtype=float)  # dome_h * (dome_w + 1)
    ray_eps: float  # offset for spawned rays, relative to the scene's extent
    scene_radius: float
