//! Reflection of SPIR-V: which (set, binding) a shader uses, with what descriptor type and
//! name, and its specialization constants by name and id. Only what pipeline creation checks a
//! node's declared bindings and constants against. (rspirv-reflect 0.9 could not parse glslc's `OpExecutionModeId` for `LocalSizeId`,
//! which `--target-env=vulkan1.3` emits, hence this small reader.)
//!
//! ```
//! // A module with no descriptors reflects to an empty map.
//! let words: [u32; 5] = [0x0723_0203, 0x0001_0600, 0, 1, 0];
//! let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
//! assert!(shadel_rg::reflect::descriptor_bindings(&bytes).unwrap().is_empty());
//! ```

use std::collections::{BTreeMap, HashMap, HashSet};

use ash::vk;

/// One descriptor a shader uses.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReflectedBinding {
    pub ty: vk::DescriptorType,
    /// The variable's name, else its block's (may be empty).
    pub name: String,
}

/// One instruction: its opcode and operand words.
type Instruction = (u32, Vec<u32>);

/// The module's version word and its instructions, after the header.
fn instructions(spirv: &[u8]) -> Result<(u32, Vec<Instruction>), String> {
    if !spirv.len().is_multiple_of(4) || spirv.len() < 20 {
        return Err(format!("{} bytes is not a SPIR-V module", spirv.len()));
    }
    let words: Vec<u32> =
        spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    if words[0] != 0x0723_0203 {
        return Err("bad SPIR-V magic number".into());
    }
    let mut out = Vec::new();
    let mut i = 5;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        if count == 0 || i + count > words.len() {
            return Err(format!("truncated instruction at word {i}"));
        }
        out.push((words[i] & 0xffff, words[i + 1..i + count].to_vec()));
        i += count;
    }
    Ok((words[1], out))
}

/// The string operand starting at `w` (nul-terminated, padded to words).
fn string(w: &[u32]) -> String {
    let bytes: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).take_while(|&b| b != 0).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// A compute shader's workgroup size (`local_size_x/y/z`), from `OpExecutionMode LocalSize` or
/// `OpExecutionModeId LocalSizeId` (whose operands are constants); `None` for a module without
/// one (a vertex or fragment shader).
///
/// ```
/// assert_eq!(shadel_rg::reflect::local_size(&[3, 2, 0x23, 7, 0, 6, 1, 0, 1, 0, 0, 0, 0, 0,
///     0, 0, 0, 0, 0, 0]).unwrap(), None);
/// ```
pub fn local_size(spirv: &[u8]) -> Result<Option<[u32; 3]>, String> {
    let (_, instructions) = instructions(spirv)?;
    let mut constants = HashMap::new();
    let mut size = None;
    for (op, w) in &instructions {
        match *op {
            // OpExecutionMode entry LocalSize (17) x y z
            16 if w.len() >= 5 && w[1] == 17 => size = Some(Err([w[2], w[3], w[4]])),
            // OpExecutionModeId entry LocalSizeId (38) x y z (constant ids)
            331 if w.len() >= 5 && w[1] == 38 => size = Some(Ok([w[2], w[3], w[4]])),
            // OpConstant type id value
            43 if w.len() >= 3 => {
                constants.insert(w[1], w[2]);
            }
            _ => {}
        }
    }
    match size {
        None => Ok(None),
        Some(Err(literal)) => Ok(Some(literal)),
        Some(Ok(ids)) => {
            let value = |id: u32| {
                constants.get(&id).copied().ok_or_else(|| {
                    format!(
                        "local size operand {id} is not a constant (a specialization constant?)"
                    )
                })
            };
            Ok(Some([value(ids[0])?, value(ids[1])?, value(ids[2])?]))
        }
    }
}

/// A specialization constant a shader declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReflectedSpecConstant {
    /// Its `constant_id`.
    pub id: u32,
    /// Whether it is a 32-bit float (else a 32-bit integer or a bool).
    pub float: bool,
}

/// Name → specialization constant, for every `layout(constant_id = N) const …` the module
/// declares (names need the module's `OpName`s; an unnamed constant is left out).
///
/// ```
/// let c = shadel_rg::reflect::spec_constants(&[0x03, 0x02, 0x23, 0x07, 0, 0, 0, 0, 0, 0, 0, 0,
///     0, 0, 0, 0, 0, 0, 0, 0]).unwrap();
/// assert!(c.is_empty());
/// ```
pub fn spec_constants(spirv: &[u8]) -> Result<BTreeMap<String, ReflectedSpecConstant>, String> {
    let (_, instructions) = instructions(spirv)?;
    let (mut names, mut ids, mut floats, mut constants) =
        (HashMap::new(), HashMap::new(), HashSet::new(), Vec::new());
    for (op, w) in &instructions {
        match *op {
            // OpName
            5 if !w.is_empty() => {
                names.insert(w[0], string(&w[1..]));
            }
            // OpDecorate SpecId (1)
            71 if w.len() >= 3 && w[1] == 1 => {
                ids.insert(w[0], w[2]);
            }
            // OpTypeFloat
            22 if !w.is_empty() => {
                floats.insert(w[0]);
            }
            // OpSpecConstantTrue 48, OpSpecConstantFalse 49, OpSpecConstant 50: type, id
            48..=50 if w.len() >= 2 => constants.push((w[0], w[1])),
            _ => {}
        }
    }
    let mut out = BTreeMap::new();
    for (ty, id) in constants {
        if let (Some(name), Some(&spec_id)) = (names.get(&id), ids.get(&id)) {
            out.insert(
                name.clone(),
                ReflectedSpecConstant { id: spec_id, float: floats.contains(&ty) },
            );
        }
    }
    Ok(out)
}

/// (set, binding) → descriptor, for the variables the entry points use (SPIR-V ≥ 1.4 lists
/// them in `OpEntryPoint`; older modules: every descriptor variable).
pub fn descriptor_bindings(spirv: &[u8]) -> Result<BTreeMap<(u32, u32), ReflectedBinding>, String> {
    let (version, instructions) = instructions(spirv)?;
    let (mut set, mut binding, mut buffer_block) = (HashMap::new(), HashMap::new(), HashSet::new());
    let (mut names, mut pointers, mut types, mut vars) =
        (HashMap::new(), HashMap::new(), HashMap::new(), Vec::new());
    let mut interface: Option<HashSet<u32>> = None;
    for (op, w) in &instructions {
        let (op, w) = (*op, w.as_slice());
        match op {
            // OpName
            5 if !w.is_empty() => {
                names.insert(w[0], string(&w[1..]));
            }
            // OpEntryPoint: model, id, name (nul-terminated words), interface ids
            15 if w.len() >= 2 => {
                let name_words = w[2..]
                    .iter()
                    .position(|x| x.to_le_bytes().contains(&0))
                    .map_or(w.len() - 2, |p| p + 1);
                let ids = w[2 + name_words..].iter().copied();
                interface.get_or_insert_with(HashSet::new).extend(ids);
            }
            // OpDecorate: DescriptorSet 34, Binding 33, BufferBlock 3
            71 if w.len() >= 2 => match w[1] {
                34 if w.len() >= 3 => {
                    set.insert(w[0], w[2]);
                }
                33 if w.len() >= 3 => {
                    binding.insert(w[0], w[2]);
                }
                3 => {
                    buffer_block.insert(w[0]);
                }
                _ => {}
            },
            // OpTypePointer: id, storage class, pointee
            32 if w.len() >= 3 => {
                pointers.insert(w[0], (w[1], w[2]));
            }
            // Types a descriptor can point at: image 25, sampler 26, sampled image 27, array 28,
            // runtime array 29, struct 30, acceleration structure 5341.
            25..=30 | 5341 if !w.is_empty() => {
                types.insert(w[0], (op, w.to_vec()));
            }
            // OpVariable: type, id, storage class
            59 if w.len() >= 3 => vars.push((w[0], w[1], w[2])),
            _ => {}
        }
    }
    let mut out = BTreeMap::new();
    for (ptr, id, class) in vars {
        let (Some(&s), Some(&b)) = (set.get(&id), binding.get(&id)) else { continue };
        if version >= 0x0001_0400 && interface.as_ref().is_some_and(|ids| !ids.contains(&id)) {
            continue;
        }
        let mut pointee = pointers
            .get(&ptr)
            .map(|p| p.1)
            .ok_or_else(|| format!("variable {id} has no pointer type"))?;
        // Arrays of descriptors: look at the element.
        while let Some((28 | 29, w)) = types.get(&pointee) {
            pointee = w[1];
        }
        let ty = match class {
            12 => vk::DescriptorType::STORAGE_BUFFER,
            2 if buffer_block.contains(&pointee) => vk::DescriptorType::STORAGE_BUFFER,
            2 => vk::DescriptorType::UNIFORM_BUFFER,
            0 => match types.get(&pointee) {
                Some((5341, _)) => vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
                Some((25, w)) if w.get(6) == Some(&2) => vk::DescriptorType::STORAGE_IMAGE,
                Some((25, _)) => vk::DescriptorType::SAMPLED_IMAGE,
                Some((26, _)) => vk::DescriptorType::SAMPLER,
                Some((27, _)) => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                _ => return Err(format!("descriptor variable {id} (set {s}, binding {b}) has a type this reader does not know")),
            },
            _ => continue,
        };
        let name = names
            .get(&id)
            .filter(|n| !n.is_empty())
            .or_else(|| names.get(&pointee))
            .cloned()
            .unwrap_or_default();
        out.insert((s, b), ReflectedBinding { ty, name });
    }
    Ok(out)
}
