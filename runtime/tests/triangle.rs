//! Renders one triangle offscreen with dynamic rendering and reads it back.

mod common;

use downpour_runtime::vulkan::vk;
use downpour_runtime::vulkan::{
    read_rgba8, save_png, Access, ColorAttachment, GraphicsShaders, GraphicsState, Image, ImageDesc, Pipeline,
    PipelineLayout, RenderingDesc, RuntimeError,
};

const VERTEX: &str = r#"#version 450
const vec2 corners[3] = vec2[](vec2(-0.5, -0.5), vec2(0.5, -0.5), vec2(0.0, 0.5));
void main() { gl_Position = vec4(corners[gl_VertexIndex], 0.0, 1.0); }
"#;

const FRAGMENT: &str = r#"#version 450
layout(location = 0) out vec4 color;
void main() { color = vec4(1.0, 0.5, 0.25, 1.0); }
"#;

const SIZE: u32 = 64;
const CLEAR: [f32; 4] = [0.0, 0.0, 1.0, 1.0];

fn near(actual: [u8; 4], expected: [u8; 4]) -> bool {
    actual.iter().zip(expected).all(|(&a, e)| (i32::from(a) - i32::from(e)).abs() <= 1)
}

#[test]
fn triangle_covers_the_centre_and_not_the_corner() {
    let device = common::validating_device();
    let vertex = common::compile(glslang::ShaderStage::Vertex, VERTEX);
    let fragment = common::compile(glslang::ShaderStage::Fragment, FRAGMENT);
    let format = vk::Format::R8G8B8A8_UNORM;
    let layout = PipelineLayout::new(&device, &[], 0).expect("layout");
    let pipeline = Pipeline::graphics(
        &device,
        GraphicsShaders { name: "triangle", vertex: &vertex, fragment: &fragment },
        &layout,
        &GraphicsState::fullscreen(format),
        None,
    )
    .expect("pipeline");
    let target = Image::new(&device, "triangle target", ImageDesc::color_target(format, SIZE, SIZE)).expect("target");

    device
        .submit_and_wait("triangle", |rec| {
            rec.transition(&target, Access::Nothing, Access::ColorAttachmentWrite);
            rec.begin_rendering(&RenderingDesc {
                extent: target.extent(),
                color: &[ColorAttachment { view: target.view(), clear: Some(CLEAR) }],
                depth: None,
            });
            rec.bind_pipeline(&pipeline);
            rec.draw(3, 1);
            rec.end_rendering();
            Ok(())
        })
        .expect("render");

    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("triangle.png");
    let pixels = save_png(&device, &target, Access::ColorAttachmentWrite, &path).expect("save");
    let centre = pixels.pixel(SIZE / 2, SIZE / 2).expect("centre");
    let corner = pixels.pixel(0, 0).expect("corner");
    assert!(near(centre, [255, 128, 64, 255]), "centre is {centre:?}");
    assert_eq!(corner, [0, 0, 255, 255], "corner is {corner:?}");
    assert_eq!(pixels.pixel(SIZE, 0), None);

    // The PNG on disk holds the same pixels.
    let decoder = png::Decoder::new(std::fs::File::open(&path).expect("open png"));
    let mut reader = decoder.read_info().expect("png header");
    let mut decoded = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut decoded).expect("png data");
    assert_eq!((frame.width, frame.height), (SIZE, SIZE));
    assert_eq!(&decoded[..frame.buffer_size()], &pixels.pixels[..]);

    // A second read-back starts from where the first left the image.
    let again = read_rgba8(&device, &target, Access::TransferRead).expect("read again");
    assert_eq!(again, pixels);

    drop((pipeline, layout, target));
    common::finish(device);
}

#[test]
fn only_rgba8_images_can_be_read_back() {
    let device = common::validating_device();
    let hdr = Image::new(&device, "hdr", ImageDesc::color_target(vk::Format::A2B10G10R10_UNORM_PACK32, 4, 4))
        .expect("hdr target");
    let err = read_rgba8(&device, &hdr, Access::Nothing).unwrap_err();
    assert!(matches!(err, RuntimeError::UnsupportedReadbackFormat { .. }), "{err:?}");
    drop(hdr);
    common::finish(device);
}
