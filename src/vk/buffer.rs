//! Storage buffers through gpu-allocator, with upload and readback through staging buffers so that
//! the same code is right on a discrete GPU (device-local, not host-visible) and on lavapipe.

use std::sync::Arc;

use anyhow::{anyhow, Context as _, Result};
use ash::vk;
use bytemuck::Pod;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::{Context, Inner};

/// A storage buffer. Freed when dropped.
pub struct Buffer {
    ctx: Arc<Inner>,
    pub(crate) raw: vk::Buffer,
    allocation: Option<Allocation>,
    size: u64,
    address: u64,
    name: String,
}

const STORAGE_USAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER.as_raw()
        | vk::BufferUsageFlags::UNIFORM_BUFFER.as_raw()
        | vk::BufferUsageFlags::TRANSFER_SRC.as_raw()
        | vk::BufferUsageFlags::TRANSFER_DST.as_raw()
        | vk::BufferUsageFlags::INDIRECT_BUFFER.as_raw()
        | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS.as_raw(),
);

impl Buffer {
    fn create(
        ctx: &Context,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self> {
        // Zero-sized buffers are invalid in Vulkan; empty arrays still get a binding.
        let size = size.max(16);
        let device = ctx.device();
        let raw = unsafe {
            device.create_buffer(
                &vk::BufferCreateInfo::default().size(size).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE),
                None,
            )
        }
        .with_context(|| format!("vkCreateBuffer failed for {name} ({size} bytes)"))?;
        let requirements = unsafe { device.get_buffer_memory_requirements(raw) };
        let allocation = ctx.inner.allocator.lock().unwrap().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.destroy_buffer(raw, None) };
                return Err(anyhow!("out of GPU memory allocating {name} ({:.1} MiB): {e}", size as f64 / 1048576.0));
            }
        };
        unsafe { device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }?;
        let address = if usage.contains(vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS) {
            unsafe { device.get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(raw)) }
        } else {
            0
        };
        ctx.name_object(raw, name);
        Ok(Self { ctx: ctx.inner.clone(), raw, allocation: Some(allocation), size, address, name: name.to_string() })
    }

    /// A device-local storage buffer of `size` bytes, zero-filled.
    pub fn zeroed(ctx: &Context, name: &str, size: u64) -> Result<Self> {
        let buffer = Self::create(ctx, name, size, STORAGE_USAGE, MemoryLocation::GpuOnly)?;
        ctx.submit(|rec| rec.fill_zero(&buffer))?;
        Ok(buffer)
    }

    /// A device-local storage buffer of `count` zeroed elements of `T`.
    pub fn zeroed_array<T: Pod>(ctx: &Context, name: &str, count: u64) -> Result<Self> {
        Self::zeroed(ctx, name, count * std::mem::size_of::<T>() as u64)
    }

    /// A device-local storage buffer of `count` 32-bit words, each `word`.
    pub fn filled_words(ctx: &Context, name: &str, count: u64, word: u32) -> Result<Self> {
        Self::filled(ctx, name, count * 4, word)
    }

    /// A device-local storage buffer of `size` bytes with every 32-bit word set to `word`.
    pub fn filled(ctx: &Context, name: &str, size: u64, word: u32) -> Result<Self> {
        let buffer = Self::create(ctx, name, size, STORAGE_USAGE, MemoryLocation::GpuOnly)?;
        ctx.submit(|rec| rec.fill(&buffer, word))?;
        Ok(buffer)
    }

    /// A device-local storage buffer holding `data`.
    pub fn from_slice<T: Pod>(ctx: &Context, name: &str, data: &[T]) -> Result<Self> {
        Self::holding(ctx, name, data, STORAGE_USAGE)
    }

    /// As `from_slice`, viewable as storage texel buffers too (`imageLoad`; `bench-loads`). Only
    /// where asked for: a buffer with that usage may only be viewed in formats a device supports
    /// for storage texel buffers, which RG32UI need not be.
    pub fn from_slice_for_image_loads<T: Pod>(ctx: &Context, name: &str, data: &[T]) -> Result<Self> {
        Self::holding(ctx, name, data, STORAGE_USAGE | vk::BufferUsageFlags::STORAGE_TEXEL_BUFFER)
    }

    fn holding<T: Pod>(ctx: &Context, name: &str, data: &[T], usage: vk::BufferUsageFlags) -> Result<Self> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let buffer = Self::create(ctx, name, bytes.len() as u64, usage, MemoryLocation::GpuOnly)?;
        buffer.write(ctx, data)?;
        Ok(buffer)
    }

    /// Overwrites the start of the buffer with `data`.
    pub fn write<T: Pod>(&self, ctx: &Context, data: &[T]) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        if bytes.is_empty() {
            return Ok(());
        }
        anyhow::ensure!(
            bytes.len() as u64 <= self.size,
            "write of {} bytes into {} ({} bytes)",
            bytes.len(),
            self.name,
            self.size
        );
        let mut staging = Self::create(
            ctx,
            &format!("{} upload", self.name),
            bytes.len() as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        let slice = staging
            .allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| anyhow!("upload buffer is not host-visible"))?;
        slice[..bytes.len()].copy_from_slice(bytes);
        staging.flush(ctx)?;
        ctx.submit(|rec| rec.copy(&staging, self, bytes.len() as u64))
    }

    /// Copies the first `count` elements back to the host.
    pub fn read<T: Pod>(&self, ctx: &Context, count: usize) -> Result<Vec<T>> {
        let bytes = (count * std::mem::size_of::<T>()) as u64;
        anyhow::ensure!(bytes <= self.size, "read of {bytes} bytes from {} ({} bytes)", self.name, self.size);
        if count == 0 {
            return Ok(Vec::new());
        }
        let staging = Self::create(
            ctx,
            &format!("{} readback", self.name),
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        ctx.submit(|rec| rec.copy(self, &staging, bytes))?;
        staging.invalidate(ctx)?;
        let slice = staging
            .allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .ok_or_else(|| anyhow!("readback buffer is not host-visible"))?;
        let mut out = vec![T::zeroed(); count];
        bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(&slice[..bytes as usize]);
        Ok(out)
    }

    /// Mapped memory that is not host-coherent must be flushed after host writes...
    fn flush(&self, ctx: &Context) -> Result<()> {
        self.sync_range(ctx, true)
    }

    /// ...and invalidated before host reads.
    fn invalidate(&self, ctx: &Context) -> Result<()> {
        self.sync_range(ctx, false)
    }

    fn sync_range(&self, ctx: &Context, flush: bool) -> Result<()> {
        let Some(a) = &self.allocation else {
            return Ok(());
        };
        if a.memory_properties().contains(vk::MemoryPropertyFlags::HOST_COHERENT) {
            return Ok(());
        }
        let atom = ctx.info().non_coherent_atom_size;
        let start = a.offset() / atom * atom;
        let range = [vk::MappedMemoryRange::default().memory(unsafe { a.memory() }).offset(start).size(vk::WHOLE_SIZE)];
        unsafe {
            if flush {
                ctx.device().flush_mapped_memory_ranges(&range)?
            } else {
                ctx.device().invalidate_mapped_memory_ranges(&range)?
            }
        }
        Ok(())
    }

    /// Its size: what a descriptor binding of the whole buffer covers.
    pub fn bytes(&self) -> u64 {
        self.size
    }

    /// The buffer's device address, for `GL_EXT_buffer_reference` (no 128 MiB binding limit).
    pub fn address(&self) -> u64 {
        self.address
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.ctx.allocator.lock().unwrap().free(a);
        }
    }
}
