// Lambert shading of instanced meshes (vtla_sim::render::Renderer).
// Colour = albedo * (ambient + (1 - ambient) * max(n . l, 0)), with the normal
// turned towards the camera (mesh winding does not matter); unlit items
// (colour.a == 0) keep their albedo.

struct View {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    light_dir: vec4<f32>,
    // x: ambient
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) n0: vec4<f32>,
    @location(7) n1: vec4<f32>,
    @location(8) n2: vec4<f32>,
    @location(9) colour: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let normal_matrix = mat3x3<f32>(v.n0.xyz, v.n1.xyz, v.n2.xyz);
    let world = model * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = view.clip_from_world * world;
    out.world = world.xyz;
    out.normal = normal_matrix * v.normal;
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_main(f: VertexOut) -> @location(0) vec4<f32> {
    var n = normalize(f.normal);
    if (dot(n, view.eye.xyz - f.world) < 0.0) {
        n = -n;
    }
    let ambient = view.params.x;
    let lambert = ambient + (1.0 - ambient) * max(dot(n, view.light_dir.xyz), 0.0);
    let shade = mix(1.0, lambert, f.colour.a);
    return vec4<f32>(f.colour.rgb * shade, 1.0);
}
