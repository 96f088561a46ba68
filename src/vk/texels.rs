//! Uniform texel buffer views: a buffer read with `texelFetch` on a `(u)samplerBuffer`. lavapipe
//! fetches texels with gathers rather than the per-lane, bounds-checked loop it emits for storage
//! buffer loads (`shadowguide bench-loads`), so the traversal and the path tracer read the scene's
//! arrays this way. The same views bind as storage texel buffers (`imageLoad`), which the probe
//! measures too.

use std::sync::Arc;

use anyhow::{Context as _, Result};
use ash::vk;

use super::buffer::Buffer;
use super::context::{Context, Inner};

/// What one texel is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TexelFormat {
    /// One `uint` (`usamplerBuffer`, `.x`).
    R32Uint,
    /// Two `uint`s (`usamplerBuffer`, `.xy`).
    Rg32Uint,
    /// Four `uint`s (`usamplerBuffer`, `.xyzw`); floats are read with `uintBitsToFloat`.
    Rgba32Uint,
}

impl TexelFormat {
    fn vk(self) -> vk::Format {
        match self {
            Self::R32Uint => vk::Format::R32_UINT,
            Self::Rg32Uint => vk::Format::R32G32_UINT,
            Self::Rgba32Uint => vk::Format::R32G32B32A32_UINT,
        }
    }

    pub fn bytes(self) -> u64 {
        match self {
            Self::R32Uint => 4,
            Self::Rg32Uint => 8,
            Self::Rgba32Uint => 16,
        }
    }
}

/// A view of a whole buffer as texels. Keep the buffer alive while the view is bound.
pub struct TexelView {
    ctx: Arc<Inner>,
    pub(crate) raw: vk::BufferView,
}

impl TexelView {
    /// Views `buffer` as texels of `format`; fails when the buffer holds more texels than the
    /// device's `maxTexelBufferElements`.
    pub fn new(ctx: &Context, buffer: &Buffer, format: TexelFormat, name: &str) -> Result<Self> {
        Self::part(ctx, buffer, format, 0, buffer.bytes() / format.bytes(), name)
    }

    /// Views `texels` texels of `buffer` from texel `first` on; `first` must start the view on the
    /// device's `minTexelBufferOffsetAlignment`.
    pub fn part(
        ctx: &Context,
        buffer: &Buffer,
        format: TexelFormat,
        first: u64,
        texels: u64,
        name: &str,
    ) -> Result<Self> {
        let offset = first * format.bytes();
        let alignment = ctx.info().min_texel_buffer_offset_alignment;
        anyhow::ensure!(
            offset.is_multiple_of(alignment),
            "{name}: a view from byte {offset} is not on the device's texel buffer offset alignment ({alignment} bytes)"
        );
        anyhow::ensure!(
            (first + texels) * format.bytes() <= buffer.bytes(),
            "{name}: texels {first}..{} lie beyond the buffer's {} bytes",
            first + texels,
            buffer.bytes()
        );
        let limit = ctx.info().max_texel_buffer_elements as u64;
        anyhow::ensure!(
            texels <= limit,
            "{name}: {texels} texels exceed the device's texel buffer limit ({limit} elements)"
        );
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw)
            .format(format.vk())
            .offset(offset)
            .range(texels * format.bytes());
        let raw = unsafe { ctx.device().create_buffer_view(&info, None) }
            .with_context(|| format!("vkCreateBufferView failed for {name}"))?;
        ctx.name_object(raw, name);
        Ok(Self { ctx: ctx.inner.clone(), raw })
    }
}

impl Drop for TexelView {
    fn drop(&mut self) {
        unsafe { self.ctx.device.destroy_buffer_view(self.raw, None) };
    }
}
