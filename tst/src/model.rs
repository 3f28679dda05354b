//! The TST model: nodes, node interfaces, scopes, constraints and per-node status.

use rade_acl::AclMessage;
use rade_constraints::expr::Relation;
use serde::{Deserialize, Serialize};

/// An argument of an elementary action or goal.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Arg {
    /// A variable or a symbolic value (`Speed2`, `AreaA`).
    Name(String),
    Num(i64),
    Str(String),
}

/// What a node does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// Children run one after the other inside the node's interval.
    Sequence(Vec<Node>),
    /// Children run inside the node's interval, possibly overlapping.
    Concurrent(Vec<Node>),
    /// `while <cond> <body>`: the body repeats while the condition (a FIPA `query-if`)
    /// holds; expanded at run time into a sequence.
    Loop {
        condition: AclMessage,
        body: Box<Node>,
    },
    /// `if <cond> then <a> else <b>`: one branch runs; chosen at run time.
    Select {
        condition: AclMessage,
        then: Box<Node>,
        otherwise: Box<Node>,
    },
    /// A goal to be expanded by planning: `goal name(args)`.
    Goal { name: String, args: Vec<Arg> },
    /// An elementary action: `name(args)`.
    Action { name: String, args: Vec<Arg> },
}

/// Where a node stands in allocation and execution: the blackboard that executors and
/// operators read and write (thesis section 3.1).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    #[default]
    Unallocated,
    Allocated,
    Executing,
    Finished,
    Failed(String),
    Aborted,
}

/// One TST node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// The node's name (`tau0`); unique within a TST.
    pub name: String,
    /// The node interface: start and end time first, then further parameters.
    pub params: Vec<String>,
    /// `with` variables: the constraint context of this node.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub with: Vec<String>,
    pub task: Task,
    /// `where` constraints, in this node's scope.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub constraints: Vec<Relation>,
    /// The platform assigned to the node (by an operator in advance, or by allocation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platform: Option<String>,
    /// Nodes in the same compound group must share one platform.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compound: Option<String>,
    #[serde(default)]
    pub status: Status,
}

impl Node {
    /// A node with a name and task and no parameters.
    pub fn new(name: impl Into<String>, task: Task) -> Node {
        Node {
            name: name.into(),
            params: Vec::new(),
            with: Vec::new(),
            task,
            constraints: Vec::new(),
            platform: None,
            compound: None,
            status: Status::Unallocated,
        }
    }

    /// The start-time variable: the first parameter, or `<name>.TS` if there is none.
    pub fn start(&self) -> String {
        self.params
            .first()
            .cloned()
            .unwrap_or_else(|| format!("{}.TS", self.name))
    }

    /// The end-time variable: the second parameter, or `<name>.TE`.
    pub fn end(&self) -> String {
        self.params
            .get(1)
            .cloned()
            .unwrap_or_else(|| format!("{}.TE", self.name))
    }

    /// The platform variable `<name>.P`.
    pub fn platform_var(&self) -> String {
        format!("{}.P", self.name)
    }

    /// The names this node's own constraints may use: its parameters, its `with`
    /// variables, and its implicit `.TS`, `.TE`, `.P`.
    pub fn scope(&self) -> Vec<String> {
        let mut s = self.params.clone();
        s.extend(self.with.iter().cloned());
        s.push(self.start());
        s.push(self.end());
        s.push(self.platform_var());
        s
    }

    /// The children (body and branches for loop and select).
    pub fn children(&self) -> Vec<&Node> {
        match &self.task {
            Task::Sequence(c) | Task::Concurrent(c) => c.iter().collect(),
            Task::Loop { body, .. } => vec![body],
            Task::Select {
                then, otherwise, ..
            } => vec![then, otherwise],
            Task::Goal { .. } | Task::Action { .. } => Vec::new(),
        }
    }

    /// Mutable children.
    pub fn children_mut(&mut self) -> Vec<&mut Node> {
        match &mut self.task {
            Task::Sequence(c) | Task::Concurrent(c) => c.iter_mut().collect(),
            Task::Loop { body, .. } => vec![body],
            Task::Select {
                then, otherwise, ..
            } => vec![then, otherwise],
            Task::Goal { .. } | Task::Action { .. } => Vec::new(),
        }
    }

    /// This node and every descendant, depth first, left to right.
    pub fn walk(&self) -> Vec<&Node> {
        let mut out = vec![self];
        for c in self.children() {
            out.extend(c.walk());
        }
        out
    }

    /// The node called `name` in this tree.
    pub fn find(&self, name: &str) -> Option<&Node> {
        self.walk().into_iter().find(|n| n.name == name)
    }

    /// The node called `name` in this tree, mutably.
    pub fn find_mut(&mut self, name: &str) -> Option<&mut Node> {
        if self.name == name {
            return Some(self);
        }
        self.children_mut()
            .into_iter()
            .find_map(|c| c.find_mut(name))
    }

    /// The leaves below this composite node in its own compound task, depth first: the
    /// work the platform allocated the node does itself (a relay's flight and hold under
    /// the relay's sequence). Empty for a leaf or a node in no compound task.
    pub fn compound_leaves(&self) -> Vec<&Node> {
        let Some(group) = self.compound.as_ref().filter(|_| !self.is_leaf()) else {
            return Vec::new();
        };
        self.walk()
            .into_iter()
            .skip(1)
            .filter(|n| n.is_leaf() && n.compound.as_ref() == Some(group))
            .collect()
    }

    /// True for elementary actions and goals.
    pub fn is_leaf(&self) -> bool {
        matches!(self.task, Task::Action { .. } | Task::Goal { .. })
    }

    /// The action or goal name of a leaf, or the node kind of a composite.
    pub fn kind(&self) -> &str {
        match &self.task {
            Task::Sequence(_) => "sequence",
            Task::Concurrent(_) => "concurrent",
            Task::Loop { .. } => "while",
            Task::Select { .. } => "if",
            Task::Goal { name, .. } | Task::Action { name, .. } => name,
        }
    }

    /// The JSON form.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
