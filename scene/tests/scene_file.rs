//! What a scene file's object keys do to the meshes it loads.

use glam::Vec3;
use shadel_scene::Scene;

/// `base_color` and `emission` on a mesh object replace its materials' colours and textures,
/// for that object only; another object of the same mesh keeps them.
#[test]
fn colours_on_a_mesh_object_override_its_materials() {
    let dir = std::env::temp_dir().join(format!("shadel-scene-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let toml = "[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\nfov_y = 40\n\
                [[object]]\nmesh = \"m.obj\"\nbase_color = [1.0, 0.0, 0.0]\nemission = [2.0, 2.0, 2.0]\n\
                [[object]]\nmesh = \"m.obj\"\ntranslate = [2.0, 0.0, 0.0]\n";
    std::fs::write(dir.join("s.toml"), toml).unwrap();
    let scene = Scene::load(dir.join("s.toml")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let material = |instance: usize| {
        let mesh = &scene.meshes[scene.instances[instance].mesh as usize];
        &scene.materials[mesh.material[0] as usize]
    };
    let (over, plain) = (material(0), material(1));
    assert_eq!((over.base_color, over.emission), (Vec3::X, Vec3::splat(2.0)));
    assert!(over.base_color_texture.is_none() && over.emission_texture.is_none());
    assert_ne!(plain.base_color, Vec3::X);
    assert_eq!(plain.emission, Vec3::ZERO);
    assert!(scene.has_light(), "the emission makes it a light");
}

/// A glTF's lights placed by its object: positions move as points, directions turn as vectors.
#[test]
fn lights_move_with_their_object() {
    use glam::Mat4;
    use shadel_scene::Light;
    let m = Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0))
        * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)
        * Mat4::from_scale(Vec3::splat(2.0));
    let spot = Light::Spot {
        position: Vec3::X,
        direction: Vec3::X,
        intensity: Vec3::ONE,
        inner_angle_deg: 10.0,
        outer_angle_deg: 20.0,
    };
    let Light::Spot { position, direction, inner_angle_deg, .. } = spot.transformed(m) else {
        unreachable!()
    };
    assert!((position - Vec3::new(1.0, 4.0, 3.0)).length() < 1e-5, "{position}");
    assert!((direction - Vec3::Y).length() < 1e-5 && inner_angle_deg == 10.0, "{direction}");
}
