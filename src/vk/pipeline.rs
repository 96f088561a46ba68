//! Compute pipelines: one shader, N bindings in set 0 (storage buffers, or uniform or storage
//! texel buffers where a slot says so), and push constants.

use std::ffi::CString;
use std::sync::Arc;

use anyhow::{Context as _, Result};
use ash::vk;

use super::buffer::Buffer;
use super::context::{Context, Inner};
use super::texels::TexelView;

/// What a binding of set 0 holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    Storage,
    /// A uniform texel buffer (`usamplerBuffer` + `texelFetch`).
    Texels,
    /// A storage texel buffer (`uimageBuffer` + `imageLoad`; only `bench-loads` reads one).
    StorageTexels,
    /// A uniform buffer (at most the device's `maxUniformBufferRange` of it is bound).
    Uniform,
}

impl Slot {
    fn descriptor_type(self) -> vk::DescriptorType {
        match self {
            Self::Storage => vk::DescriptorType::STORAGE_BUFFER,
            Self::Texels => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            Self::StorageTexels => vk::DescriptorType::STORAGE_TEXEL_BUFFER,
            Self::Uniform => vk::DescriptorType::UNIFORM_BUFFER,
        }
    }
}

/// What is bound to one slot.
#[derive(Clone, Copy)]
pub enum Binding<'a> {
    Buffer(&'a Buffer),
    Texels(&'a TexelView),
    StorageTexels(&'a TexelView),
    /// The buffer's first `maxUniformBufferRange` bytes as a uniform buffer.
    Uniform(&'a Buffer),
}

impl Binding<'_> {
    pub fn slot(&self) -> Slot {
        match self {
            Self::Buffer(_) => Slot::Storage,
            Self::Texels(_) => Slot::Texels,
            Self::StorageTexels(_) => Slot::StorageTexels,
            Self::Uniform(_) => Slot::Uniform,
        }
    }
}

pub struct Pipeline {
    ctx: Arc<Inner>,
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    set_layout: vk::DescriptorSetLayout,
    slots: Vec<Slot>,
    pub(crate) push_size: u32,
    pub(crate) name: String,
}

impl Pipeline {
    /// Creates a compute pipeline from SPIR-V with `bindings` storage buffers (bindings 0..N of
    /// set 0) and `push_size` bytes of push constants.
    pub fn new(ctx: &Context, name: &str, spirv: &[u32], bindings: u32, push_size: u32) -> Result<Self> {
        Self::with_slots(ctx, name, spirv, &vec![Slot::Storage; bindings as usize], push_size)
    }

    /// Creates a compute pipeline whose binding i holds `slots[i]`.
    pub fn with_slots(ctx: &Context, name: &str, spirv: &[u32], slots: &[Slot], push_size: u32) -> Result<Self> {
        Self::specialized(ctx, name, spirv, slots, push_size, &[])
    }

    /// As `with_slots`, with the shader's specialisation constants 0..N set to `constants` (32-bit
    /// values; a `bool` constant reads 0 or 1): the driver folds them like literals.
    pub fn specialized(
        ctx: &Context,
        name: &str,
        spirv: &[u32],
        slots: &[Slot],
        push_size: u32,
        constants: &[u32],
    ) -> Result<Self> {
        let device = ctx.device();
        let limit = 128;
        anyhow::ensure!(push_size <= limit, "{name}: {push_size} bytes of push constants (at most {limit})");
        let module = unsafe { device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(spirv), None) }
            .with_context(|| format!("vkCreateShaderModule failed for {name}"))?;
        let binding_list: Vec<_> = slots
            .iter()
            .enumerate()
            .map(|(b, slot)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b as u32)
                    .descriptor_type(slot.descriptor_type())
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let set_layout = unsafe {
            device.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&binding_list),
                None,
            )
        }?;
        let ranges = [vk::PushConstantRange { stage_flags: vk::ShaderStageFlags::COMPUTE, offset: 0, size: push_size }];
        let set_layouts = [set_layout];
        let mut layout_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_size > 0 {
            layout_info = layout_info.push_constant_ranges(&ranges);
        }
        let layout = unsafe { device.create_pipeline_layout(&layout_info, None) }?;
        let entry = CString::new("main").unwrap();
        let entries: Vec<vk::SpecializationMapEntry> = (0..constants.len() as u32)
            .map(|id| vk::SpecializationMapEntry { constant_id: id, offset: 4 * id, size: 4 })
            .collect();
        let data: &[u8] = bytemuck::cast_slice(constants);
        let specialization = vk::SpecializationInfo::default().map_entries(&entries).data(data);
        let mut stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(&entry);
        if !constants.is_empty() {
            stage = stage.specialization_info(&specialization);
        }
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
        let created = {
            let _compiling = super::DRIVER_INIT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
            unsafe { device.create_compute_pipelines(vk::PipelineCache::null(), &info, None) }
        };
        unsafe { device.destroy_shader_module(module, None) };
        let raw = created.map_err(|(_, e)| e).with_context(|| format!("creating compute pipeline {name}"))?[0];
        ctx.name_object(raw, name);
        Ok(Self {
            ctx: ctx.inner.clone(),
            raw,
            layout,
            set_layout,
            slots: slots.to_vec(),
            push_size,
            name: name.to_string(),
        })
    }

    /// A descriptor set with `buffers[i]` at binding i (every slot a storage buffer).
    pub fn bind(&self, buffers: &[&Buffer]) -> Result<DescriptorSet> {
        let bindings: Vec<Binding> = buffers.iter().map(|b| Binding::Buffer(b)).collect();
        self.bind_slots(&bindings)
    }

    /// A descriptor set with `bindings[i]` at binding i; each must match its slot.
    pub fn bind_slots(&self, bindings: &[Binding]) -> Result<DescriptorSet> {
        anyhow::ensure!(
            bindings.len() == self.slots.len(),
            "{} takes {} bindings, {} given",
            self.name,
            self.slots.len(),
            bindings.len()
        );
        for (i, (b, slot)) in bindings.iter().zip(&self.slots).enumerate() {
            anyhow::ensure!(b.slot() == *slot, "{}: binding {i} wants {slot:?}, {:?} given", self.name, b.slot());
        }
        if self.slots.is_empty() {
            return Ok(DescriptorSet { ctx: self.ctx.clone(), raw: vk::DescriptorSet::null() });
        }
        let device = &self.ctx.device;
        let pool = self.ctx.descriptor_pool.lock().unwrap();
        let layouts = [self.set_layout];
        let raw = unsafe {
            device.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default().descriptor_pool(*pool).set_layouts(&layouts),
            )
        }
        .with_context(|| format!("allocating a descriptor set for {}", self.name))?[0];
        let buffer_infos: Vec<[vk::DescriptorBufferInfo; 1]> = bindings
            .iter()
            .map(|b| match b {
                Binding::Buffer(b) => [vk::DescriptorBufferInfo { buffer: b.raw, offset: 0, range: vk::WHOLE_SIZE }],
                Binding::Uniform(b) => {
                    let range = b.bytes().min(self.ctx.info.max_uniform_buffer_range as u64);
                    [vk::DescriptorBufferInfo { buffer: b.raw, offset: 0, range }]
                }
                Binding::Texels(_) | Binding::StorageTexels(_) => [vk::DescriptorBufferInfo::default()],
            })
            .collect();
        let views: Vec<[vk::BufferView; 1]> = bindings
            .iter()
            .map(|b| match b {
                Binding::Texels(v) | Binding::StorageTexels(v) => [v.raw],
                Binding::Buffer(_) | Binding::Uniform(_) => [vk::BufferView::null()],
            })
            .collect();
        let writes: Vec<_> = bindings
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let write = vk::WriteDescriptorSet::default()
                    .dst_set(raw)
                    .dst_binding(i as u32)
                    .descriptor_type(b.slot().descriptor_type());
                match b {
                    Binding::Buffer(_) | Binding::Uniform(_) => write.buffer_info(&buffer_infos[i]),
                    Binding::Texels(_) | Binding::StorageTexels(_) => write.texel_buffer_view(&views[i]),
                }
            })
            .collect();
        unsafe { device.update_descriptor_sets(&writes, &[]) };
        drop(pool);
        Ok(DescriptorSet { ctx: self.ctx.clone(), raw })
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        unsafe {
            self.ctx.device.destroy_pipeline(self.raw, None);
            self.ctx.device.destroy_pipeline_layout(self.layout, None);
            self.ctx.device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// Buffers bound to a pipeline's bindings; freed when dropped.
pub struct DescriptorSet {
    ctx: Arc<Inner>,
    pub(crate) raw: vk::DescriptorSet,
}

impl Drop for DescriptorSet {
    fn drop(&mut self) {
        if self.raw != vk::DescriptorSet::null() {
            let pool = self.ctx.descriptor_pool.lock().unwrap();
            let _ = unsafe { self.ctx.device.free_descriptor_sets(*pool, &[self.raw]) };
        }
    }
}
