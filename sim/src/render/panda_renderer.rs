//! [`PandaRenderer`]: both Panda views of a record (robot at its start pose,
//! table, objects) from one reusable [`Renderer`].

use image::RgbImage;
use vtla::camera::{ImageProjection, PandaView, PinholeCamera};
use vtla::palette::scene_colours;
use vtla::robot::PANDA_Q0;

use super::{DrawItem, Renderer, RendererConfig, Result, RobotDrawer, TableScene};

/// Options of the Panda views.
#[derive(Clone, Debug, PartialEq)]
pub struct PandaRenderConfig {
    /// Image width (default: 128).
    pub width: u32,
    /// Image height (default: 128).
    pub height: u32,
    /// Draw the robot (default: true).
    pub robot: bool,
    /// Robot configuration (default: `PANDA_Q0`, the start pose of every record).
    pub q: Vec<f64>,
    /// Device options.
    pub renderer: RendererConfig,
}

impl Default for PandaRenderConfig {
    fn default() -> Self {
        Self {
            width: 128,
            height: 128,
            robot: true,
            q: PANDA_Q0.to_vec(),
            renderer: RendererConfig::default(),
        }
    }
}

/// Renders the [`PandaView::ALL`] views of Panda scenes. Create once, call
/// [`PandaRenderer::render`] per record: the device, pipeline, robot meshes
/// and posed robot are reused.
pub struct PandaRenderer {
    renderer: Renderer,
    cameras: Vec<PinholeCamera>,
    robot_items: Vec<DrawItem>,
}

impl PandaRenderer {
    /// Creates the device and poses the robot.
    pub fn new(config: PandaRenderConfig) -> Result<Self> {
        let mut renderer = Renderer::new(config.renderer.clone())?;
        let cameras = PandaView::ALL
            .iter()
            .map(|v| v.camera(config.width, config.height))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let robot_items = if config.robot {
            let drawer = RobotDrawer::panda(&mut renderer)
                .map_err(|e| super::RenderError::Robot(e.to_string()))?;
            drawer.items(&config.q)?
        } else {
            Vec::new()
        };
        Ok(Self {
            renderer,
            cameras,
            robot_items,
        })
    }

    /// The cameras, in [`PandaView::ALL`] order.
    pub fn cameras(&self) -> &[PinholeCamera] {
        &self.cameras
    }

    /// Changes the size of both views (same poses and fields of view; the
    /// device and the posed robot stay). Nothing happens at the current size.
    pub fn set_image_size(&mut self, width: u32, height: u32) -> Result<()> {
        if self
            .cameras
            .iter()
            .any(|c| c.image_size() != (width, height))
        {
            self.cameras = PandaView::ALL
                .iter()
                .map(|v| v.camera(width, height))
                .collect::<std::result::Result<Vec<_>, _>>()?;
        }
        Ok(())
    }

    /// The underlying renderer (adapter info, extra meshes).
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The underlying renderer, mutably (single-view renders, extra meshes).
    pub fn renderer_mut(&mut self) -> &mut Renderer {
        &mut self.renderer
    }

    /// Draw items of a scene: table, floor, objects and robot.
    pub fn items(&self, scene: &TableScene) -> Vec<DrawItem> {
        let mut items = scene.items();
        items.extend(self.robot_items.iter().cloned());
        items
    }

    /// Renders the views of `scene`, in [`PandaView::ALL`] order.
    pub fn render(&mut self, scene: &TableScene) -> Result<Vec<RgbImage>> {
        let items = self.items(scene);
        self.renderer
            .render_views(&self.cameras, &items, scene_colours::BACKGROUND)
    }
}
