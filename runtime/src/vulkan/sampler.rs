//! Samplers, including the depth-compare sampler that shadow-map PCF taps through.
//!
//! A [`SamplerDesc`] is a plain value; the presets name the samplers the effects need.

use std::sync::Arc;

use ash::vk;

use super::deferred::Retired;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result};

/// What sampler to create.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    pub filter: vk::Filter,
    pub mipmap: vk::SamplerMipmapMode,
    pub address: vk::SamplerAddressMode,
    /// With `Some`, sampling returns the comparison of the reference depth against the
    /// texel (filtered: a 2x2 percentage-closer result per tap).
    pub compare: Option<vk::CompareOp>,
}

impl SamplerDesc {
    pub fn linear_clamp() -> Self {
        Self {
            filter: vk::Filter::LINEAR,
            mipmap: vk::SamplerMipmapMode::LINEAR,
            address: vk::SamplerAddressMode::CLAMP_TO_EDGE,
            compare: None,
        }
    }

    pub fn linear_repeat() -> Self {
        Self { address: vk::SamplerAddressMode::REPEAT, ..Self::linear_clamp() }
    }

    pub fn nearest_clamp() -> Self {
        Self { filter: vk::Filter::NEAREST, mipmap: vk::SamplerMipmapMode::NEAREST, ..Self::linear_clamp() }
    }

    /// Shadow-map sampler: depth compare `reference <= stored` with linear filtering;
    /// outside the map the border is white (depth 1), i.e. lit.
    pub fn shadow_compare() -> Self {
        Self {
            filter: vk::Filter::LINEAR,
            mipmap: vk::SamplerMipmapMode::NEAREST,
            address: vk::SamplerAddressMode::CLAMP_TO_BORDER,
            compare: Some(vk::CompareOp::LESS_OR_EQUAL),
        }
    }
}

/// A sampler; dropping it retires it to the current frame.
pub struct Sampler {
    shared: Arc<DeviceShared>,
    raw: vk::Sampler,
    desc: SamplerDesc,
}

impl Sampler {
    pub fn new(device: &Device, desc: SamplerDesc) -> Result<Self> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(desc.filter)
            .min_filter(desc.filter)
            .mipmap_mode(desc.mipmap)
            .address_mode_u(desc.address)
            .address_mode_v(desc.address)
            .address_mode_w(desc.address)
            .compare_enable(desc.compare.is_some())
            .compare_op(desc.compare.unwrap_or(vk::CompareOp::ALWAYS))
            .min_lod(0.0)
            .max_lod(vk::LOD_CLAMP_NONE)
            .border_color(vk::BorderColor::FLOAT_OPAQUE_WHITE);
        // SAFETY: the device is valid and info is fully initialised.
        let raw = unsafe { device.shared.raw.create_sampler(&info, None) }.map_err(vk_error("vkCreateSampler"))?;
        Ok(Self { shared: Arc::clone(&device.shared), raw, desc })
    }

    pub fn raw(&self) -> vk::Sampler {
        self.raw
    }

    pub fn desc(&self) -> &SamplerDesc {
        &self.desc
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        self.shared.retire(Retired::Sampler(self.raw));
    }
}
